#include "server/surveillance/trunk_lean.h"

#include <functional>
#include <vector>

#include <gtest/gtest.h>

namespace posewatch {
namespace {

constexpr double kRate = 100;

std::vector<TrunkLeanEvent> Feed(
    const std::function<double(double)>& tilt, double seconds,
    const std::function<bool(double)>& walking = [](double) { return false; }) {
  TrunkLean lean;
  std::vector<TrunkLeanEvent> out;
  for (int f = 0; f < static_cast<int>(seconds * kRate); ++f) {
    const double t = f / kRate;
    if (auto e = lean.Push(t, tilt(t), walking(t))) out.push_back(*e);
  }
  return out;
}

// From 5 degrees up to 5 + BY and back, rising from FROM for RISE seconds,
// falling for FALL.
std::function<double(double)> Lean(double from, double by, double rise, double fall) {
  return [=](double t) {
    if (t < from || t >= from + rise + fall) return 5.0;
    if (t < from + rise) return 5.0 + by * (t - from) / rise;
    return 5.0 + by * (1 - (t - from - rise) / fall);
  };
}

TEST(TrunkLean, ALeanForwardAndBackIsOneWithItsTimes) {
  const std::vector<TrunkLeanEvent> e = Feed(Lean(2, 20, 1.0, 0.8), 6);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_NEAR(e[0].start, 2.0, 0.02);
  EXPECT_NEAR(e[0].peak, 3.0, 0.02);
  EXPECT_NEAR(e[0].end, 3.8, 0.02);
  EXPECT_NEAR(e[0].lean_deg, 20, 0.1);
  EXPECT_FALSE(e[0].from_walking);
}

TEST(TrunkLean, TooSmallOrNotBackIsNone) {
  EXPECT_TRUE(Feed(Lean(2, 8, 1.0, 1.0), 6).empty()) << "8 degrees";
  EXPECT_TRUE(Feed(Lean(2, 20, 1.0, 10.0), 14).empty()) << "5 degrees back in 2.5 s";
  // Straightening slowly is one once it has come back far enough.
  ASSERT_EQ(Feed(Lean(2, 20, 1.0, 5.0), 10).size(), 1u);
  // Bending over and staying there (or lying down).
  EXPECT_TRUE(Feed([](double t) { return t < 2 ? 5.0 : 70.0; }, 10).empty());
}

TEST(TrunkLean, SayWhetherTheTrunkWasWalkingWhenItBegan) {
  const std::vector<TrunkLeanEvent> e =
      Feed(Lean(3, 15, 0.8, 0.8), 8, [](double t) { return t < 3.2; });
  ASSERT_EQ(e.size(), 1u);
  EXPECT_TRUE(e[0].from_walking);
}

TEST(TrunkLean, TwoLeansInARowAreTwo) {
  const auto first = Lean(1, 15, 1, 1), second = Lean(6, 25, 0.7, 1.2);
  const std::vector<TrunkLeanEvent> e =
      Feed([&](double t) { return t < 5 ? first(t) : second(t); }, 10);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_NEAR(e[0].peak, 2.0, 0.02);
  EXPECT_NEAR(e[1].peak, 6.7, 0.02);
  EXPECT_NEAR(e[1].lean_deg, 25, 0.1);
}

}  // namespace
}  // namespace posewatch
