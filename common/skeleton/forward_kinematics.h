#pragma once
// Forward kinematics: global position and rotation of every joint and End
// Site from local transforms. A job in the ozz sense: it validates its
// inputs and allocates nothing, so it can run on the per-frame path.

#include <span>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "common/motion/pose_track.h"
#include "common/skeleton/skeleton.h"

namespace posewatch {

struct ForwardKinematicsJob {
  const Skeleton* skeleton = nullptr;
  std::span<const glm::dquat> local_rotations;
  std::span<const glm::dvec3> local_translations;
  std::span<glm::dvec3> global_positions;  // output, one per joint
  std::span<glm::dquat> global_rotations;  // output, one per joint

  bool Validate() const;
  bool Run() const;  // false when Validate() fails
};

// Global transforms of every frame of a track, frame-major like the track.
struct GlobalTrack {
  int joint_count = 0;
  int frame_count = 0;
  std::vector<glm::dvec3> positions;
  std::vector<glm::dquat> rotations;

  const glm::dvec3& Position(int f, int j) const {
    return positions[static_cast<size_t>(f) * joint_count + j];
  }
  const glm::dquat& Rotation(int f, int j) const {
    return rotations[static_cast<size_t>(f) * joint_count + j];
  }
  // The point at OFFSET in joint J's frame (a remote on its segment).
  glm::dvec3 PointOn(int f, int j, const glm::dvec3& offset) const {
    return Position(f, j) + Rotation(f, j) * offset;
  }
};

GlobalTrack ComputeGlobalTrack(const Skeleton& skeleton, const PoseTrack& track);

}  // namespace posewatch
