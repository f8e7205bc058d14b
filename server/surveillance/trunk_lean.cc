#include "server/surveillance/trunk_lean.h"

#include <algorithm>
#include <cmath>

namespace posewatch {

TrunkLean::TrunkLean(const TrunkLeanOptions& options)
    : options_(options),
      half_frames_(std::max(1, static_cast<int>(std::lround(options.max_half_s * options.rate)))),
      settle_frames_(std::max(1, static_cast<int>(std::lround(options.settle_s * options.rate)))),
      ring_(static_cast<size_t>(2 * half_frames_ + settle_frames_ + 2)) {}

long long TrunkLean::LowestRecent() const {
  const long long last = frames_ - 1;
  long long low = std::max(0LL, last - half_frames_);
  // The latest of equal lows, as Push keeps it.
  for (long long k = low + 1; k <= last; ++k) {
    if (At(k).tilt <= At(low).tilt) low = k;
  }
  return low;
}

std::optional<TrunkLeanEvent> TrunkLean::Push(double time, double tilt, bool walking) {
  const long long k = frames_++;
  ring_[static_cast<size_t>(k) % ring_.size()] = {time, tilt, walking};
  if (!leaning_) {
    if (low_ < 0 || tilt <= At(low_).tilt) {
      low_ = k;
    } else if (k - low_ > half_frames_) {
      low_ = LowestRecent();
    }
    // Where the rise began: the low's tilt may have been a while before.
    rise_ = std::max(rise_, low_);
    if (tilt <= At(low_).tilt + options_.rise_deg) rise_ = k;
    if (tilt - At(low_).tilt >= options_.min_lean_deg) {
      leaning_ = true;
      peak_ = after_ = k;
    }
    return std::nullopt;
  }
  if (tilt > At(peak_).tilt) {
    peak_ = after_ = k;
  } else if (tilt < At(after_).tilt) {
    after_ = k;
  }
  const bool back = At(peak_).tilt - At(after_).tilt >= options_.min_return_deg;
  // Back far enough, and the tilt settled, rising again, or max_half_s past the peak.
  if (back &&
      (tilt - At(after_).tilt >= options_.rising_again_deg ||
       (k - peak_ >= settle_frames_ && At(k - settle_frames_).tilt - tilt < options_.settle_deg) ||
       k - peak_ >= half_frames_)) {
    const TrunkLeanEvent event{At(rise_).time, At(peak_).time, At(after_).time,
                               At(peak_).tilt - At(low_).tilt, At(rise_).walking};
    leaning_ = false;
    low_ = rise_ = after_;
    return event;
  }
  // Too slow (lying down, bending over and staying): not a lean from the low
  // it began at, but perhaps from the lowest tilt of the last max_half_s.
  if (peak_ - low_ > half_frames_ || (!back && k - peak_ > half_frames_)) {
    leaning_ = false;
    low_ = rise_ = LowestRecent();
  }
  return std::nullopt;
}

}  // namespace posewatch
