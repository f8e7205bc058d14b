#pragma once
// One reconstructed pose as it leaves the reconstruction: local joint
// rotations of the database skeleton (the root's is its global rotation),
// the root in metres with the ground at 0, the action and which remotes
// were missing. Surveillance, recording and viewers take it from here.

#include <cstdint>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace posewatch {

struct PoseFrame {
  double time = 0;
  glm::dvec3 root_position{0.0};
  std::vector<glm::dquat> rotations;
  int label = 0;
  float confidence = 0;
  uint32_t missing_sites = 0;
};

}  // namespace posewatch
