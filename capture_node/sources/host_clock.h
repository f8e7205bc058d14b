#pragma once
// The capture node's clock for host timestamps: the wall clock when the
// node started, carried on by the monotonic clock. So timestamps never go
// back when NTP steps the wall clock (the server refuses a stream that runs
// backwards), and they still read as dates.

#include <chrono>
#include <cstdint>

#include "proto/wire_convert.h"

namespace posewatch {

class HostClock {
 public:
  HostClock() : wall_start_(WallClockMicros()), steady_start_(std::chrono::steady_clock::now()) {}
  int64_t Now() const {
    return wall_start_ + std::chrono::duration_cast<std::chrono::microseconds>(
                             std::chrono::steady_clock::now() - steady_start_)
                             .count();
  }

 private:
  int64_t wall_start_;
  std::chrono::steady_clock::time_point steady_start_;
};

}  // namespace posewatch
