#include "common/skeleton/forward_kinematics.h"

namespace posewatch {

bool ForwardKinematicsJob::Validate() const {
  if (skeleton == nullptr) return false;
  const size_t n = skeleton->joints.size();
  return local_rotations.size() == n && local_translations.size() == n &&
         global_positions.size() == n && global_rotations.size() == n;
}

bool ForwardKinematicsJob::Run() const {
  if (!Validate()) return false;
  const std::vector<Joint>& joints = skeleton->joints;
  for (size_t j = 0; j < joints.size(); ++j) {
    const int p = joints[j].parent;
    if (p < 0) {
      global_positions[j] = local_translations[j];
      global_rotations[j] = local_rotations[j];
    } else {
      global_positions[j] = global_positions[p] + global_rotations[p] * local_translations[j];
      global_rotations[j] = global_rotations[p] * local_rotations[j];
    }
  }
  return true;
}

GlobalTrack ComputeGlobalTrack(const Skeleton& skeleton, const PoseTrack& track) {
  GlobalTrack out;
  out.joint_count = track.joint_count;
  out.frame_count = track.frame_count;
  out.positions.resize(track.rotations.size());
  out.rotations.resize(track.rotations.size());
  const size_t n = static_cast<size_t>(track.joint_count);
  for (int f = 0; f < track.frame_count; ++f) {
    const size_t k = static_cast<size_t>(f) * n;
    ForwardKinematicsJob job{&skeleton, track.Rotations(f), track.Translations(f),
                             std::span(out.positions).subspan(k, n),
                             std::span(out.rotations).subspan(k, n)};
    job.Run();
  }
  return out;
}

}  // namespace posewatch
