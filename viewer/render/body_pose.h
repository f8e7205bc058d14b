#pragma once
// A body to draw: points, the bones between them and how thick each is.

#include <vector>

#include <glm/vec3.hpp>

namespace posewatch {

struct BodyPose {
  std::vector<glm::vec3> joints;  // world, metres, y up, floor at 0
  std::vector<int> parents;       // -1 for the root
  std::vector<float> radii;       // per joint: of the bone from its parent (the root: its own)
  glm::vec3 colour{0.35f, 0.62f, 0.9f};
};

}  // namespace posewatch
