#pragma once
// Wall-clock pacing of recorded streams (simulated takes, replayed logs):
// what is OFFSET seconds into the stream is due that long after the start,
// or at once with FAST; host timestamps are the start plus the offset.

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "proto/wire_convert.h"

namespace posewatch {

class Pacer {
 public:
  explicit Pacer(bool fast) : fast_(fast), start_(WallClockMicros()) {}
  bool Due(double offset) const { return fast_ || offset <= Elapsed(); }
  double Wait(double offset) const { return fast_ ? 0.0 : std::max(0.0, offset - Elapsed()); }
  int64_t HostTime(double offset) const { return start_ + std::llround(offset * 1e6); }
  // Fast streams go out in slices, so the link is fed while the source runs.
  static constexpr int kFastSlice = 20;
  bool fast() const { return fast_; }

 private:
  double Elapsed() const { return (WallClockMicros() - start_) * 1e-6; }
  bool fast_;
  int64_t start_;
};

}  // namespace posewatch
