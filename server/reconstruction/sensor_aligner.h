#pragma once
// Sensor frames at any rate in, frames at the database rate out: each output
// frame averages the accelerations and angular velocities that arrived since
// the previous one (a box filter, so a 100 Hz stream is not aliased down to
// 30 Hz) and takes the latest orientation. A site that sent nothing in an
// interval keeps its last reading and is reported missing. It is where the
// reconstruction meets its input, so it takes any value: readings are
// clamped to kReadingLimit, a non-finite one counts as not sent, and a
// stream that resumes after more than kRestartAfter seconds of silence
// starts a new grid there (one step, not a frame per tick of the gap).

#include <cmath>

#include "common/sensors/sensor_input.h"

namespace posewatch {

struct AlignedFrame {
  double time = 0;
  SensorFrame readings;
  SiteMask present;  // sites heard from during the interval
};

inline constexpr double kReadingLimit = 1e4;  // m/s^2 and rad/s, far past any sensor

// IN as the reconstruction takes it: accel and gyro clamped to
// kReadingLimit, the orientation normalised. False (OUT untouched) when IN
// has a non-finite value or no orientation.
bool SanitizeReading(const SensorReading& in, SensorReading* out);

class SensorAligner {
 public:
  static constexpr double kRestartAfter = 1.0;  // s

  explicit SensorAligner(double rate) : period_(1.0 / rate) {}

  // Calls EMIT(const AlignedFrame&) for every database-rate tick that INPUT completes.
  template <class Emit>
  void Push(const SensorInput& input, Emit&& emit) {
    if (!std::isfinite(input.time)) return;
    if (!started_) Start(input);
    if (input.time > next_tick_ + kRestartAfter) {
      if (Accumulated()) emit(Tick());
      start_ = next_tick_ = input.time;
      ticks_ = 0;
    }
    while (input.time > next_tick_ + 1e-9) {
      emit(Tick());
      Advance();
    }
    Accumulate(input);
    if (input.time >= next_tick_ - 1e-9) {
      emit(Tick());
      Advance();
    }
  }

 private:
  // Tick times are computed, not summed, so hours of stream do not drift.
  void Advance() { next_tick_ = start_ + static_cast<double>(++ticks_) * period_; }
  void Start(const SensorInput& input);
  void Accumulate(const SensorInput& input);
  bool Accumulated() const;
  const AlignedFrame& Tick();

  double period_;
  bool started_ = false;
  double start_ = 0, next_tick_ = 0;
  long long ticks_ = 0;
  SensorFrame last_{};
  std::array<glm::dvec3, kSensorSiteCount> accel_sum_{}, gyro_sum_{};
  std::array<int, kSensorSiteCount> count_{};
  AlignedFrame out_;
};

}  // namespace posewatch
