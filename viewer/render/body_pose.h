#pragma once
// A body to draw: joint positions and the bones between them.

#include <vector>

#include <glm/vec3.hpp>

namespace posewatch {

struct BodyPose {
  std::vector<glm::vec3> joints;  // world, metres, y up, floor at 0
  std::vector<int> parents;       // -1 for the root
  glm::vec3 colour{0.35f, 0.62f, 0.9f};
};

}  // namespace posewatch
