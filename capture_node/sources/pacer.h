#pragma once
// Wall-clock pacing of recorded streams (simulated takes, replayed logs):
// what is OFFSET seconds into the stream is due that long after the start,
// or at once with FAST; host timestamps are the start plus the offset. The
// start is the first time the pacer is asked, so a source made ahead of
// its use (the capacity benchmark makes all of them first) owes no burst.

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "proto/wire_convert.h"

namespace posewatch {

class Pacer {
 public:
  explicit Pacer(bool fast) : fast_(fast) {}
  bool Due(double offset) const { return fast_ || offset <= Elapsed(); }
  double Wait(double offset) const { return fast_ ? 0.0 : std::max(0.0, offset - Elapsed()); }
  int64_t HostTime(double offset) const { return Start() + std::llround(offset * 1e6); }
  // Fast streams go out in slices, so the link is fed while the source runs.
  static constexpr int kFastSlice = 20;
  bool fast() const { return fast_; }

 private:
  int64_t Start() const {
    if (start_ < 0) start_ = WallClockMicros();
    return start_;
  }
  double Elapsed() const { return (WallClockMicros() - Start()) * 1e-6; }
  bool fast_;
  mutable int64_t start_ = -1;  // set on first use (a source is used by one thread)
};

}  // namespace posewatch
