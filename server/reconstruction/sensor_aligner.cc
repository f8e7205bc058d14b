#include "server/reconstruction/sensor_aligner.h"

namespace posewatch {

void SensorAligner::Accumulate(const SensorInput& input) {
  for (int s = 0; s < kSensorSiteCount; ++s) {
    if (!input.present[s]) continue;
    accel_sum_[s] += input.readings[s].accel;
    gyro_sum_[s] += input.readings[s].gyro;
    last_[s].orientation = input.readings[s].orientation;
    ++count_[s];
  }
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
