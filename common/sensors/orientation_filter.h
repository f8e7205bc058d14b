#pragma once
// Orientation of a remote from its gyro, with tilt pulled towards the measured
// gravity direction (a Mahony-style proportional complementary filter). Yaw
// has no reference, so it drifts with the gyro bias, as it does live.

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace posewatch {

class OrientationFilter {
 public:
  // GAIN: how fast tilt converges to gravity, per second. UP: world up axis.
  OrientationFilter(double gain, const glm::dvec3& up) : gain_(gain), up_(up) {}

  void Reset(const glm::dquat& orientation) { q_ = orientation; }
  const glm::dquat& orientation() const { return q_; }

  // GYRO in rad/s and ACCEL (specific force) in m/s^2, both in the sensor frame.
  const glm::dquat& Update(const glm::dvec3& gyro, const glm::dvec3& accel, double dt);

 private:
  double gain_;
  glm::dvec3 up_;
  glm::dquat q_{1, 0, 0, 0};
};

}  // namespace posewatch
