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
  long long low = last;
  for (long long k = std::max(0LL, last - half_frames_); k < last; ++k) {
    if (At(k).tilt < At(low).tilt) low = k;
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
  // A slow straightening ends a lean when the ring has no room for more.
  if (back &&
      (tilt - At(after_).tilt >= options_.rising_again_deg ||
       (k - peak_ >= settle_frames_ && At(k - settle_frames_).tilt - tilt < options_.settle_deg) ||
       k - peak_ >= half_frames_)) {
    const TrunkLeanEvent event{At(low_).time, At(peak_).time, At(after_).time,
                               At(peak_).tilt - At(low_).tilt, At(low_).walking};
    leaning_ = false;
    low_ = after_;
    return event;
  }
  // Too slow for a lean (lying down, bending over and staying): not one.
  if (peak_ - low_ > half_frames_ || (!back && k - peak_ > half_frames_)) {
    leaning_ = false;
    low_ = LowestRecent();
  }
  return std::nullopt;
}

}  // namespace posewatch
