#include "proto/vmc/vmc_pose.h"

#include "common/skeleton/forward_kinematics.h"

namespace posewatch {

glm::dvec3 ToUnity(const glm::dvec3& p) {
  return {-p.x, p.y, p.z};
}

glm::dquat ToUnity(const glm::dquat& q) {
  // Mirroring x keeps a rotation about x and turns those about y and z the other way.
  return {q.w, q.x, -q.y, -q.z};
}

Result<VmcPose> VmcPose::Create(const SkeletonInfo& info) {
  VmcPose v;
  v.skeleton_ = info.skeleton;
  const size_t n = info.skeleton.joints.size();
  bool hips = false;
  for (size_t j = 0; j < n && j < info.humanoid.size(); ++j) {
    if (info.humanoid[j].empty()) continue;
    int parent = info.skeleton.joints[j].parent;
    while (parent >= 0 && info.humanoid[parent].empty()) {
      parent = info.skeleton.joints[parent].parent;
    }
    v.joints_.push_back(static_cast<int>(j));
    v.parents_.push_back(parent);
    v.bones_.push_back({info.humanoid[j], {}, {}});
    hips |= info.humanoid[j] == "Hips";
  }
  if (v.bones_.empty()) {
    return Error{"skeleton '" + info.name +
                 "' names no humanoid bones: add a [humanoid] table to its mapping file"};
  }
  if (!hips) return Error{"skeleton '" + info.name + "': no joint is the humanoid Hips"};
  if (info.t_pose.size() != n) {
    return Error{"skeleton '" + info.name +
                 "' comes without a T-pose, which VMC sends rotations from (the server is older "
                 "than this program, or could not make one for this rig: its log says why)"};
  }
  // The T-pose's rotations in the room; its positions are not needed.
  std::vector<glm::dvec3> offsets(n, glm::dvec3(0)), positions(n);
  v.t_pose_.resize(n);
  ForwardKinematicsJob t_pose{&v.skeleton_, info.t_pose, offsets, positions, v.t_pose_};
  if (!t_pose.Run()) return Error{"skeleton '" + info.name + "': its T-pose does not fit it"};
  for (const Joint& j : info.skeleton.joints) v.offsets_.push_back(j.offset * info.metres_per_unit);
  v.positions_.resize(n);
  v.globals_.resize(n);
  return v;
}

const std::vector<VmcBone>& VmcPose::Compute(const glm::dvec3& root,
                                             std::span<const glm::dquat> rotations) {
  static const std::vector<VmcBone> kNone;
  offsets_[0] = root;
  ForwardKinematicsJob job{&skeleton_, rotations, offsets_, positions_, globals_};
  if (!job.Run()) return kNone;
  // A bone's rotation in the room from its T-pose, and then from its parent's.
  const auto from_t_pose = [&](int j) { return globals_[j] * glm::inverse(t_pose_[j]); };
  for (size_t b = 0; b < bones_.size(); ++b) {
    const int j = joints_[b], p = parents_[b];
    glm::dvec3 position = positions_[j];
    glm::dquat rotation = from_t_pose(j);
    if (p >= 0) {
      const glm::dquat to_parent = glm::inverse(from_t_pose(p));
      position = to_parent * (positions_[j] - positions_[p]);
      rotation = to_parent * rotation;
    }
    bones_[b].position = glm::vec3(ToUnity(position));
    bones_[b].rotation = glm::quat(ToUnity(glm::normalize(rotation)));
  }
  return bones_;
}

}  // namespace posewatch
