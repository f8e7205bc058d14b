#include "capture_node/body/body_stream.h"

#include <glm/gtc/constants.hpp>
#include <glm/gtx/quaternion.hpp>

#include "common/sensors/wiimote_constants.h"

namespace posewatch {

BodyStream::BodyStream(const BodyStreamOptions& options)
    : options_(options), filter_(wiimote::kOrientationTiltGain, options.up) {}

std::optional<SensorReading> BodyStream::Push(double time, const glm::dvec3& accel,
                                              const glm::dvec3& gyro) {
  if (!calibrated_) {
    if (glm::length(gyro - (rest_count_ ? gyro_sum_ / double(rest_count_) : gyro)) >
        options_.max_rest_gyro) {
      rest_count_ = 0;  // moved: start the rest period again
      ++restarts_;
    }
    if (rest_count_ == 0) {
      rest_start_ = time;
      accel_sum_ = gyro_sum_ = glm::dvec3(0.0);
    }
    accel_sum_ += accel;
    gyro_sum_ += gyro;
    ++rest_count_;
    if (time - rest_start_ < options_.rest_seconds) return std::nullopt;
    bias_ = gyro_sum_ / double(rest_count_);
    const glm::dvec3 gravity_up = glm::normalize(accel_sum_ / double(rest_count_));
    mount_ = glm::rotation(gravity_up, options_.up);
    lowpass_ = mount_ * (accel_sum_ / double(rest_count_));
    filter_.Reset(glm::dquat(1, 0, 0, 0));  // the T-pose: segment aligned with the world
    calibrated_ = true;
    last_time_ = time;
    return std::nullopt;
  }
  const double dt = std::max(time - last_time_, 1e-4);
  last_time_ = time;
  const double alpha = 1.0 - std::exp(-2.0 * glm::pi<double>() * options_.accel_cutoff_hz * dt);
  lowpass_ += alpha * (mount_ * accel - lowpass_);
  SensorReading r;
  r.accel = lowpass_;
  r.gyro = mount_ * (gyro - bias_);
  r.orientation = filter_.Update(r.gyro, r.accel, dt);
  return r;
}

}  // namespace posewatch
