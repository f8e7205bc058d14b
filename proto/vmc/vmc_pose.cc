#include "proto/vmc/vmc_pose.h"

#include <algorithm>
#include <cstdio>

#include "common/skeleton/forward_kinematics.h"

namespace posewatch {

glm::dvec3 ToUnity(const glm::dvec3& p) {
  return {-p.x, p.y, p.z};
}

glm::dquat ToUnity(const glm::dquat& q) {
  // Mirroring x keeps a rotation about x and turns those about y and z the other way.
  return {q.w, q.x, -q.y, -q.z};
}

namespace {

// Avatar tools take a bone's rotation from its T-pose. It is sent as the
// rotation from the rig's rest (every rotation zero), so the rig must stand
// in a T-pose at rest: up the spine, the legs down, the arms out sideways.
// A rig exported with every bone along one local axis (cc-base, bandai)
// does not, and would need rest rotations per bone, which are not kept.
Status CheckRestPose(const SkeletonInfo& info) {
  const std::vector<Joint>& joints = info.skeleton.joints;
  const auto find = [&](const char* bone) {
    const auto it = std::find(info.humanoid.begin(), info.humanoid.end(), bone);
    return it == info.humanoid.end() ? -1 : static_cast<int>(it - info.humanoid.begin());
  };
  // At rest every joint's frame is the root's, so a chain's offsets add up.
  // Zero when FROM is not above TO in the rig: nothing to check then.
  const auto rest_direction = [&](int from, int to) {
    glm::dvec3 d(0);
    int j = to;
    for (; j >= 0 && j != from; j = joints[j].parent) d += joints[j].offset;
    return j == from && glm::length(d) > 0 ? glm::normalize(d) : glm::dvec3(0);
  };
  struct Expect {
    const char *from, *to;
    glm::dvec3 direction;
    bool either_way;  // along the axis, either sign (which side is left is the rig's)
  };
  for (const Expect& e : {Expect{"Hips", "Head", {0, 1, 0}, false},
                          {"LeftUpperLeg", "LeftLowerLeg", {0, -1, 0}, false},
                          {"RightUpperLeg", "RightLowerLeg", {0, -1, 0}, false},
                          {"LeftUpperArm", "LeftLowerArm", {1, 0, 0}, true},
                          {"RightUpperArm", "RightLowerArm", {1, 0, 0}, true}}) {
    const int from = find(e.from), to = find(e.to);
    if (from < 0 || to < 0) continue;
    const glm::dvec3 d = rest_direction(from, to);
    if (d == glm::dvec3(0)) continue;
    const double along = glm::dot(d, e.direction);
    if ((e.either_way ? std::abs(along) : along) < 0.8) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "(%.2f, %.2f, %.2f)", d.x, d.y, d.z);
      return Error{"skeleton '" + info.name + "' is not in a T-pose at rest: from " + e.from +
                   " to " + e.to + " points " + buf +
                   "; VMC needs rotations from a T-pose, which this rig cannot give"};
    }
  }
  return {};
}

}  // namespace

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
  if (Status rest = CheckRestPose(info); !rest) return rest.error();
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
  for (size_t b = 0; b < bones_.size(); ++b) {
    const int j = joints_[b], p = parents_[b];
    glm::dvec3 position = positions_[j];
    glm::dquat rotation = globals_[j];
    if (p >= 0) {
      const glm::dquat to_parent = glm::inverse(globals_[p]);
      position = to_parent * (positions_[j] - positions_[p]);
      rotation = to_parent * globals_[j];
    }
    bones_[b].position = glm::vec3(ToUnity(position));
    bones_[b].rotation = glm::quat(ToUnity(glm::normalize(rotation)));
  }
  return bones_;
}

}  // namespace posewatch
