#include "server/surveillance/trunk_posture.h"

#include <functional>

#include <gtest/gtest.h>

namespace posewatch {
namespace {

constexpr double kRate = 100;

// A trunk whose tilt follows TILT(t), still unless MOVING(t).
std::vector<PostureTransition> Feed(
    const std::function<double(double)>& tilt, double seconds, TrunkPosture* posture,
    const std::function<bool(double)>& moving = [](double) { return false; }) {
  std::vector<PostureTransition> out;
  for (int f = 0; f < static_cast<int>(seconds * kRate); ++f) {
    const double t = f / kRate;
    TrunkState s;
    s.valid = true;
    s.tilt_deg = tilt(t);
    // Moving: the force swings by half a g from frame to frame.
    s.accel_g = moving(t) ? (f % 2 ? 1.5 : 0.5) : 1.0;
    s.gyro = moving(t) ? 2.0 : 0.05;
    if (auto tr = posture->Push(t, s)) out.push_back(*tr);
  }
  posture->Finish();
  return out;
}

// TILT degrees between FROM and TO seconds, 5 degrees elsewhere.
std::function<double(double)> Hold(double from, double to, double tilt) {
  return [=](double t) { return t >= from && t < to ? tilt : 5.0; };
}

TEST(TrunkPosture, SittingDownAndStandingUpAreTransitionsWithTheirTimes) {
  TrunkPosture p;
  const std::vector<PostureTransition> tr = Feed(Hold(3, 8, 40), 12, &p);
  ASSERT_EQ(tr.size(), 2u);
  EXPECT_EQ(tr[0].kind, "sit_down");
  EXPECT_NEAR(tr[0].time, 3, 0.02);  // when it began, not when it was taken
  EXPECT_EQ(tr[1].kind, "stand_up");
  EXPECT_NEAR(tr[1].time, 8, 0.02);
  ASSERT_EQ(p.segments().size(), 3u);
  EXPECT_EQ(p.segments()[1].posture, Posture::kSitting);
  EXPECT_NEAR(p.segments()[1].end - p.segments()[1].start, 5, 0.02);
}

TEST(TrunkPosture, LyingDownAndGettingUpAreTransitions) {
  TrunkPosture p;
  const std::vector<PostureTransition> tr = Feed(Hold(2, 7, 88), 10, &p);
  ASSERT_EQ(tr.size(), 2u);
  EXPECT_EQ(tr[0].kind, "lie_down");
  EXPECT_NEAR(tr[0].time, 2, 0.02);
  EXPECT_EQ(tr[1].kind, "get_up");
  EXPECT_NEAR(tr[1].time, 7, 0.02);
  EXPECT_NEAR(p.Seconds()[static_cast<int>(Posture::kLying)], 5, 0.02);
}

TEST(TrunkPosture, LyingFromSittingThenSittingUpAgain) {
  // D12: sit, lie back, sit up again.
  TrunkPosture p;
  const std::vector<PostureTransition> tr =
      Feed([](double t) { return t < 1   ? 5.0
                                 : t < 4 ? 40.0
                                 : t < 8 ? 85.0
                                         : 40.0; }, 12, &p);
  ASSERT_EQ(tr.size(), 3u);
  EXPECT_EQ(tr[0].kind, "sit_down");
  EXPECT_EQ(tr[1].kind, "lie_down");
  EXPECT_NEAR(tr[1].time, 4, 0.02);
  EXPECT_EQ(tr[2].kind, "get_up");  // lying to sitting
  EXPECT_EQ(p.segments().back().posture, Posture::kSitting);
}

TEST(TrunkPosture, ABendOrASwingingTrunkIsNoTransition) {
  TrunkPosture bend;
  EXPECT_TRUE(Feed(Hold(3, 3.6, 80), 8, &bend).empty()) << "a 0.6 s bend";
  // Jogging: the tracked tilt swings far, but the trunk is never still.
  TrunkPosture jog;
  EXPECT_TRUE(
      Feed([](double t) { return t < 1 ? 5.0 : 70.0; }, 10, &jog, [](double t) { return t >= 1; })
          .empty());
  ASSERT_EQ(jog.segments().size(), 1u);
  EXPECT_EQ(jog.segments()[0].posture, Posture::kUpright);
}

TEST(TrunkPosture, NamesOfTransitions) {
  EXPECT_EQ(TransitionName(Posture::kUpright, Posture::kSitting), "sit_down");
  EXPECT_EQ(TransitionName(Posture::kSitting, Posture::kUpright), "stand_up");
  EXPECT_EQ(TransitionName(Posture::kSitting, Posture::kLying), "lie_down");
  EXPECT_EQ(TransitionName(Posture::kLying, Posture::kUpright), "get_up");
  EXPECT_EQ(TransitionName(Posture::kUnknown, Posture::kUpright), "");
}

}  // namespace
}  // namespace posewatch
