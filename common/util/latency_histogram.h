#pragma once
// Latencies counted into fixed buckets 10% wide (10 us to about 14 s), so
// a live path can count every event without allocating and still report
// percentiles to within a bucket.

#include <array>
#include <cstdint>

namespace posewatch {

class LatencyHistogram {
 public:
  static constexpr int kBuckets = 150;
  static constexpr double kFirstEdge = 10e-6;  // s: bucket 0 ends here
  static constexpr double kGrowth = 1.1;

  void Add(double seconds);
  // The upper edge of the bucket holding the Q-th value (0 <= Q <= 1), at
  // most the largest value seen; 0 when empty.
  double Percentile(double q) const;
  uint64_t count() const { return count_; }
  double max() const { return max_; }
  void Merge(const LatencyHistogram& other);

 private:
  std::array<uint64_t, kBuckets> counts_{};
  uint64_t count_ = 0;
  double max_ = 0;
};

}  // namespace posewatch
