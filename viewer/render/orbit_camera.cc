#include "viewer/render/orbit_camera.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/vec2.hpp>

namespace posewatch {

glm::vec3 OrbitCamera::Eye() const {
  return target + distance * glm::vec3(std::cos(pitch) * std::sin(yaw), std::sin(pitch),
                                       std::cos(pitch) * std::cos(yaw));
}

glm::mat4 OrbitCamera::View() const {
  return glm::lookAt(Eye(), target, glm::vec3(0, 1, 0));
}

glm::mat4 OrbitCamera::Projection(float aspect) const {
  return glm::perspective(glm::radians(45.0f), aspect, 0.05f, 100.0f);
}

void OrbitCamera::Turn(float dyaw, float dpitch) {
  yaw += dyaw;
  pitch = std::clamp(pitch + dpitch, -0.2f, 1.5f);
}

void OrbitCamera::Zoom(float factor) {
  distance = std::clamp(distance * factor, 0.8f, 30.0f);
}

void OrbitCamera::Follow(const glm::vec3& point, float amount) {
  target.x += amount * (point.x - target.x);
  target.z += amount * (point.z - target.z);
  target.y += amount * (std::max(point.y, 0.5f) - target.y);
  // However fast the body moves (a replay at 16x), it stays in frame.
  const glm::vec2 lag(point.x - target.x, point.z - target.z);
  const float behind = glm::length(lag);
  if (behind > kMaxLag) {
    target.x += lag.x * (1 - kMaxLag / behind);
    target.z += lag.y * (1 - kMaxLag / behind);
  }
}

}  // namespace posewatch
