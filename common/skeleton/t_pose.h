#pragma once
// A rig's T-pose, the pose avatar tools take every bone's rotation from (VMC
// out): upright, the arms out sideways, the legs down, the person facing +z
// with its left on +x and y up. Made from the rig's neutral pose (the mean
// of its frames), which gives each bone its twist as a person has it (a
// knee's front to the front), whatever the rig's own axes are at rest: the
// trunk is turned as a whole to put the head above the hips, and each arm
// and leg bone the shortest way to point where the T-pose has it. The rest
// (spine curve, shoulders, feet, toes, fingers, eyes, jaw) keep their
// neutral rotation from their parent.

#include <span>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "common/skeleton/skeleton.h"
#include "common/util/result.h"

namespace posewatch {

// The mean of poses, joint by joint: each rotation on the side (q or -q) of
// the sum so far, summed, then normalised. Add allocates nothing after the
// first pose.
class PoseAverage {
 public:
  // The local rotations of every joint; the root's with the heading taken
  // out (the person facing +z). A pose of another joint count is ignored.
  void Add(std::span<const glm::dquat> pose);
  size_t count() const { return count_; }
  std::vector<glm::dquat> Mean() const;  // empty before any pose

 private:
  std::vector<glm::dquat> sum_;
  size_t count_ = 0;
};

// The T-pose's local rotations (the root's in the room) from NEUTRAL, the
// rig's neutral pose facing +z; HUMANOID names each joint's Unity bone (or
// is empty); UP is the rig's up axis. An error when the rig names no Hips,
// or its up is not y (VMC's is; a z-up rig would be sent lying down).
Result<std::vector<glm::dquat>> MakeTPose(const Skeleton& skeleton,
                                          const std::vector<std::string>& humanoid,
                                          std::vector<glm::dquat> neutral, const glm::dvec3& up);

}  // namespace posewatch
