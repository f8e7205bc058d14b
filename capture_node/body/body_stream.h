#pragma once
// A remote's readings turned into its body segment's: a T-pose rest period
// at the start gives the gyro bias and the sensor-to-segment alignment (the
// rotation taking measured gravity to the segment's up, as the database's
// rest pose is a T-pose with every segment aligned to the world); then
// accelerations are low-pass filtered (thesis 3.3) and the orientation is
// integrated from the gyro with tilt pulled towards gravity.

#include <optional>

#include "common/sensors/orientation_filter.h"
#include "common/sensors/virtual_sensors.h"

namespace posewatch {

struct BodyStreamOptions {
  double rest_seconds = 2.0;     // T-pose period
  double accel_cutoff_hz = 8.0;  // first-order low pass
  double max_rest_gyro = 0.15;   // rad/s: above this the person moved during the T-pose
  glm::dvec3 up{0, 1, 0};        // world up of the database
};

class BodyStream {
 public:
  explicit BodyStream(const BodyStreamOptions& options);

  // One raw reading at TIME (s). Returns the segment reading once calibrated;
  // nullopt during the rest period. A rest period spoiled by motion starts again.
  std::optional<SensorReading> Push(double time, const glm::dvec3& accel, const glm::dvec3& gyro);

  bool calibrated() const { return calibrated_; }
  const glm::dvec3& gyro_bias() const { return bias_; }
  const glm::dquat& mount() const { return mount_; }
  int restarts() const { return restarts_; }

 private:
  BodyStreamOptions options_;
  bool calibrated_ = false;
  double rest_start_ = -1;
  int rest_count_ = 0;
  glm::dvec3 accel_sum_{0.0}, gyro_sum_{0.0};
  glm::dvec3 bias_{0.0};
  glm::dquat mount_{1, 0, 0, 0};
  glm::dvec3 lowpass_{0.0};
  double last_time_ = 0;
  int restarts_ = 0;
  OrientationFilter filter_;
};

}  // namespace posewatch
