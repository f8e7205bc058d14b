#pragma once
// A camera circling a target (the body), y up: drag to turn, scroll to zoom.

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

namespace posewatch {

struct OrbitCamera {
  glm::vec3 target{0, 0.9f, 0};
  float yaw = 0.6f;     // radians around y
  float pitch = 0.25f;  // radians above the horizon
  float distance = 4.0f;
  static constexpr float kMaxLag = 0.3f;  // m on the floor between the body and the target

  glm::vec3 Eye() const;
  glm::mat4 View() const;
  glm::mat4 Projection(float aspect) const;
  void Turn(float dyaw, float dpitch);
  void Zoom(float factor);
  // Follows the body smoothly on the floor plane.
  void Follow(const glm::vec3& point, float amount);
};

}  // namespace posewatch
