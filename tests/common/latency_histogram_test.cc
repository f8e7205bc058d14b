#include "common/util/latency_histogram.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace posewatch {
namespace {

TEST(LatencyHistogram, PercentilesAreWithinABucketOfTheTrueOnes) {
  LatencyHistogram h;
  EXPECT_EQ(h.Percentile(0.99), 0);
  // 1..1000 ms, once each: p50 is 500 ms, p99 990 ms.
  for (int ms = 1; ms <= 1000; ++ms) h.Add(ms * 1e-3);
  EXPECT_EQ(h.count(), 1000u);
  EXPECT_DOUBLE_EQ(h.max(), 1.0);
  for (auto [q, truth] : {std::pair{0.5, 0.5}, {0.99, 0.99}, {0.01, 0.01}}) {
    const double p = h.Percentile(q);
    EXPECT_GE(p, truth) << q;  // an upper edge: never below
    EXPECT_LE(p, truth * LatencyHistogram::kGrowth) << q;
  }
  EXPECT_DOUBLE_EQ(h.Percentile(1.0), 1.0);  // capped at the largest seen
}

TEST(LatencyHistogram, OddValuesLandAtTheEnds) {
  LatencyHistogram h;
  h.Add(-1);  // a clock stepped back
  h.Add(0);
  EXPECT_LE(h.Percentile(1.0), LatencyHistogram::kFirstEdge);
  h.Add(std::numeric_limits<double>::quiet_NaN());
  h.Add(1e9);  // beyond the last edge
  EXPECT_EQ(h.count(), 4u);
  EXPECT_DOUBLE_EQ(h.max(), 1e9);
  EXPECT_GT(h.Percentile(0.75), 10.0);
}

TEST(LatencyHistogram, MergeAddsCounts) {
  LatencyHistogram a, b;
  for (int i = 0; i < 99; ++i) a.Add(0.001);
  b.Add(0.5);
  a.Merge(b);
  EXPECT_EQ(a.count(), 100u);
  EXPECT_LE(a.Percentile(0.99), 0.001 * LatencyHistogram::kGrowth);
  EXPECT_DOUBLE_EQ(a.Percentile(1.0), 0.5);
}

}  // namespace
}  // namespace posewatch
