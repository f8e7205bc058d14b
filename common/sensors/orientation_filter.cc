#include "common/sensors/orientation_filter.h"

#include <cmath>

#include "common/math/rotation.h"
#include "common/sensors/wiimote_constants.h"

namespace posewatch {

const glm::dquat& OrientationFilter::Update(const glm::dvec3& gyro, const glm::dvec3& accel,
                                            double dt) {
  q_ = glm::normalize(q_ * ExpMap(gyro * dt));
  const double norm = glm::length(accel);
  // Trust the accelerometer as a gravity reference only near 1 g: during
  // impacts and swings it measures motion, not tilt.
  const double g = wiimote::kStandardGravity;
  const double trust = std::max(0.0, 1.0 - std::abs(norm - g) / (0.2 * g));
  if (trust > 0) {
    const glm::dvec3 measured = accel / norm;
    const glm::dvec3 predicted = glm::inverse(q_) * up_;
    q_ = glm::normalize(q_ * ExpMap(glm::cross(measured, predicted) * (gain_ * trust * dt)));
  }
  return q_;
}

}  // namespace posewatch
