#pragma once
// So many at once, then so many a second: what a client may ask of the
// server that costs it (history queries, new takes). Times are the caller's
// steady clock, in seconds.

#include <algorithm>

namespace posewatch {

class RateLimit {
 public:
  RateLimit(double burst, double per_second, double now)
      : burst_(burst), per_second_(per_second), left_(burst), at_(now) {}
  // One more now, counted; false: none is left, and nothing is counted.
  bool Take(double now) {
    left_ = std::min(burst_, left_ + (now - at_) * per_second_);
    at_ = now;
    if (left_ < 1) return false;
    left_ -= 1;
    return true;
  }
  // As if never used: forgetting it changes nothing.
  bool Full(double now) const { return left_ + (now - at_) * per_second_ >= burst_; }

 private:
  double burst_, per_second_;
  double left_, at_;
};

}  // namespace posewatch
