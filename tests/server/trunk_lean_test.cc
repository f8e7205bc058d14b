#include "server/surveillance/trunk_lean.h"

#include <functional>
#include <vector>

#include <gtest/gtest.h>

namespace posewatch {
namespace {

std::vector<TrunkLeanEvent> Feed(
    const std::function<double(double)>& tilt, double seconds,
    const std::function<bool(double)>& walking = [](double) { return false; }, double rate = 100) {
  TrunkLeanOptions options;
  options.rate = rate;
  TrunkLean lean(options);
  std::vector<TrunkLeanEvent> out;
  for (int f = 0; f < static_cast<int>(seconds * rate); ++f) {
    const double t = f / rate;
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
  for (double rate : {100.0, 50.0}) {
    const std::vector<TrunkLeanEvent> e = Feed(
        Lean(2, 20, 1.0, 0.8), 6, [](double) { return false; }, rate);
    ASSERT_EQ(e.size(), 1u) << rate << " Hz";
    EXPECT_NEAR(e[0].start, 2.05, 0.021) << "where it rose a degree";
    EXPECT_NEAR(e[0].peak, 3.0, 0.021);
    EXPECT_NEAR(e[0].end, 3.8, 0.021);
    EXPECT_NEAR(e[0].lean_deg, 20, 0.5);
    EXPECT_FALSE(e[0].from_walking);
  }
}

TEST(TrunkLean, TooSmallOrNotBackIsNone) {
  EXPECT_TRUE(Feed(Lean(2, 8, 1.0, 1.0), 6).empty()) << "8 degrees";
  EXPECT_TRUE(Feed(Lean(2, 20, 1.0, 10.0), 14).empty()) << "5 degrees back in 2.5 s";
  // Bending over and staying there (or lying down).
  EXPECT_TRUE(Feed([](double t) { return t < 2 ? 5.0 : 70.0; }, 10).empty());
}

TEST(TrunkLean, ASlowStraighteningEndsTheLean2Point5SAfterItsPeak) {
  // 4 degrees a second back: 10 of 20 back when 2.5 s are over.
  const std::vector<TrunkLeanEvent> e = Feed(Lean(2, 20, 1.0, 5.0), 10);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_NEAR(e[0].peak, 3.0, 0.02);
  EXPECT_NEAR(e[0].end, 5.5, 0.02);
}

TEST(TrunkLean, ALeanEndsWhenTheTiltRisesAgain) {
  // Back to 8 degrees at 3.8 s, then forward again at once.
  const auto tilt = [](double t) {
    return t < 2     ? 5.0
           : t < 3   ? 5 + 20 * (t - 2)
           : t < 3.8 ? 25 - 21.25 * (t - 3)
                     : 8 + 10 * (t - 3.8);
  };
  const std::vector<TrunkLeanEvent> e = Feed(tilt, 4.5);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_NEAR(e[0].end, 3.8, 0.02);
}

TEST(TrunkLean, SayWhetherTheTrunkWasWalkingWhenItBegan) {
  // Walking until the rise begins, then still.
  std::vector<TrunkLeanEvent> e = Feed(Lean(3, 15, 0.8, 0.8), 8, [](double t) { return t < 3.1; });
  ASSERT_EQ(e.size(), 1u);
  EXPECT_TRUE(e[0].from_walking);
  // Walking until 2 s before it: still when the lean began, though the
  // lowest tilt before it was while walking.
  e = Feed(Lean(3, 15, 0.8, 0.8), 8, [](double t) { return t < 1; });
  ASSERT_EQ(e.size(), 1u);
  EXPECT_FALSE(e[0].from_walking);
  // Walking only once it has begun (standing up quickly swings the force).
  e = Feed(Lean(3, 15, 0.8, 0.8), 8, [](double t) { return t > 3.2; });
  ASSERT_EQ(e.size(), 1u);
  EXPECT_FALSE(e[0].from_walking);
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
