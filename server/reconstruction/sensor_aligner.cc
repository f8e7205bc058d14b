#include "server/reconstruction/sensor_aligner.h"

#include <algorithm>
#include <cmath>

#include <glm/glm.hpp>

namespace posewatch {
namespace {

bool Finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

glm::dvec3 Clamped(const glm::dvec3& v) {
  return glm::clamp(v, glm::dvec3(-kReadingLimit), glm::dvec3(kReadingLimit));
}

}  // namespace

bool SanitizeReading(const SensorReading& in, SensorReading* out) {
  const glm::dquat& q = in.orientation;
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  if (!Finite(in.accel) || !Finite(in.gyro) || !std::isfinite(n) || n < 1e-6) return false;
  out->accel = Clamped(in.accel);
  out->gyro = Clamped(in.gyro);
  out->orientation = q / n;
  return true;
}

void SensorAligner::Start(const SensorInput& input) {
  started_ = true;
  start_ = next_tick_ = input.time;
  for (int s = 0; s < kSensorSiteCount; ++s) {
    if (!SanitizeReading(input.readings[s], &last_[s])) last_[s] = SensorReading{};
  }
}

void SensorAligner::Accumulate(const SensorInput& input) {
  for (int s = 0; s < kSensorSiteCount; ++s) {
    SensorReading r;
    if (!input.present[s] || !SanitizeReading(input.readings[s], &r)) continue;
    accel_sum_[s] += r.accel;
    gyro_sum_[s] += r.gyro;
    last_[s].orientation = r.orientation;
    ++count_[s];
  }
}

bool SensorAligner::Accumulated() const {
  return std::any_of(count_.begin(), count_.end(), [](int c) { return c > 0; });
}

const AlignedFrame& SensorAligner::Tick() {
  out_.time = next_tick_;
  for (int s = 0; s < kSensorSiteCount; ++s) {
    out_.present[s] = count_[s] > 0;
    if (count_[s] > 0) {
      last_[s].accel = accel_sum_[s] / static_cast<double>(count_[s]);
      last_[s].gyro = gyro_sum_[s] / static_cast<double>(count_[s]);
    }
    out_.readings[s] = last_[s];
    accel_sum_[s] = gyro_sum_[s] = glm::dvec3(0.0);
    count_[s] = 0;
  }
  return out_;
}

}  // namespace posewatch
