#pragma once
// What the viewer draws of a rig. With humanoid bone names (the mapping's
// [humanoid] table, sent with the skeleton) it is the major bones only, the
// trunk, head and limbs with a person's thickness, so a rig of 100 joints
// does not show as a tangle of finger and twist bones. Without, every joint
// as a thin capsule. Made once per skeleton.

#include <span>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "common/skeleton/skeleton.h"
#include "viewer/render/body_pose.h"

namespace posewatch {

class BodyShape {
 public:
  BodyShape() = default;
  // HUMANOID: per joint, its Unity bone name or empty (or no names at all).
  BodyShape(const Skeleton& skeleton, double metres_per_unit,
            const std::vector<std::string>& humanoid);

  // The body of a pose: the root's position (metres) and every joint's
  // local rotation. BODY is left as it was if the pose does not fit.
  void Pose(const glm::dvec3& root, std::span<const glm::dquat> local, BodyPose* body);
  size_t parts() const { return parts_.size(); }

 private:
  struct Part {
    int joint = -1;   // -1: the head's top, past the head joint
    int parent = -1;  // a part
    float radius = 0;
  };
  Skeleton skeleton_;
  std::vector<Part> parts_;
  int head_ = -1, neck_ = -1;                         // joints the head's top is found from
  std::vector<glm::dvec3> translations_, positions_;  // per joint, metres
  std::vector<glm::dquat> rotations_;
};

}  // namespace posewatch
