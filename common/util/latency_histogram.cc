#include "common/util/latency_histogram.h"

#include <algorithm>
#include <cmath>

namespace posewatch {
namespace {

double UpperEdge(int bucket) {
  return LatencyHistogram::kFirstEdge * std::pow(LatencyHistogram::kGrowth, bucket);
}

}  // namespace

void LatencyHistogram::Add(double seconds) {
  // Negative (a clock stepped back) counts as the fastest, NaN as the slowest.
  int bucket = kBuckets - 1;
  if (!(seconds > kFirstEdge)) {
    bucket = seconds <= kFirstEdge ? 0 : kBuckets - 1;
  } else {
    const double b = std::ceil(std::log(seconds / kFirstEdge) / std::log(kGrowth));
    bucket = b < kBuckets - 1 ? static_cast<int>(b) : kBuckets - 1;
  }
  ++counts_[bucket];
  ++count_;
  if (seconds > max_) max_ = seconds;
}

double LatencyHistogram::Percentile(double q) const {
  if (count_ == 0) return 0;
  const uint64_t rank = std::max<uint64_t>(1, static_cast<uint64_t>(std::ceil(q * count_)));
  uint64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    seen += counts_[b];
    if (seen >= rank) return std::min(UpperEdge(b), max_);
  }
  return max_;
}

void LatencyHistogram::Merge(const LatencyHistogram& other) {
  for (int b = 0; b < kBuckets; ++b) counts_[b] += other.counts_[b];
  count_ += other.count_;
  max_ = std::max(max_, other.max_);
}

}  // namespace posewatch
