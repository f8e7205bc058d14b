#include "server/surveillance/trunk_tracker.h"

#include <cmath>

#include <glm/gtc/constants.hpp>

#include "common/sensors/wiimote_constants.h"

namespace posewatch {

double TiltDegrees(const glm::dquat& q, const glm::dvec3& axis, const glm::dvec3& up) {
  const double c = glm::clamp(glm::dot(q * axis, up), -1.0, 1.0);
  return std::acos(c) * 180.0 / glm::pi<double>();
}

const TrunkState& TrunkTracker::Push(const SensorInput& in) {
  const int chest = static_cast<int>(SensorSite::kChest);
  const int waist = static_cast<int>(SensorSite::kWaist);
  state_.valid = false;
  std::optional<glm::dvec3> axis;
  int site = -1;
  if (in.present[chest]) {
    site = chest;
    const SensorReading& r = in.readings[chest];
    if (first_time_ < 0) first_time_ = in.time;
    if (!chest_axis_) {
      axis_sum_ += glm::inverse(r.orientation) * up_;
      if (in.time - first_time_ >= reference_seconds_) chest_axis_ = glm::normalize(axis_sum_);
    }
    axis = chest_axis_;
  } else if (in.present[waist]) {
    site = waist;
    axis = glm::dvec3(0, 1, 0);
  }
  if (!axis) return state_;
  const SensorReading& r = in.readings[site];
  state_.valid = true;
  state_.site = static_cast<SensorSite>(site);
  state_.up = r.orientation * *axis;
  state_.tilt_deg = TiltDegrees(r.orientation, *axis, up_);
  state_.accel = r.accel;
  state_.accel_g = glm::length(r.accel) / wiimote::kStandardGravity;
  state_.gyro = glm::length(r.gyro);
  return state_;
}

}  // namespace posewatch
