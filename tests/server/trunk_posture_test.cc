#include "server/surveillance/trunk_posture.h"

#include <functional>

#include <gtest/gtest.h>

namespace posewatch {
namespace {

// A trunk whose tilt follows TILT(t), still unless MOVING(t) (walking:
// the force swings by half a g from frame to frame) or TURNING(t) (the
// rates only: neither still nor walking).
std::vector<PostureTransition> Feed(
    const std::function<double(double)>& tilt, double seconds, TrunkPosture* posture,
    const std::function<bool(double)>& moving = [](double) { return false; },
    const std::function<bool(double)>& turning = [](double) { return false; }) {
  const double rate = posture->options().rate;
  std::vector<PostureTransition> out;
  for (int f = 0; f < static_cast<int>(seconds * rate); ++f) {
    const double t = f / rate;
    TrunkState s;
    s.valid = true;
    s.tilt_deg = tilt(t);
    s.accel_g = moving(t) ? (f % 2 ? 1.5 : 0.5) : 1.0;
    s.gyro = moving(t) || turning(t) ? 2.0 : 0.05;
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

// A lean forward of 20 degrees from FROM: 1 s forward, 0.8 s back.
double LeanAt(double from, double t) {
  if (t < from || t >= from + 1.8) return 5.0;
  return t < from + 1 ? 5.0 + 20 * (t - from) : 25.0 - 25 * (t - from - 1);
}

TEST(TrunkPosture, SittingAsUprightAsStandingIsToldByTheLeansAroundIt) {
  // A belt remote that tilts 5 degrees seated and standing: sitting down
  // at 3-4.8 s, standing up at 9-10.8. At 100 and 50 frames a second.
  for (double rate : {100.0, 50.0}) {
    PostureOptions options;
    options.rate = rate;
    TrunkPosture p(options);
    const std::vector<PostureTransition> tr =
        Feed([](double t) { return t < 7 ? LeanAt(3, t) : LeanAt(9, t); }, 14, &p);
    ASSERT_EQ(tr.size(), 2u) << rate << " Hz";
    EXPECT_EQ(tr[0].kind, "sit_down");
    EXPECT_NEAR(tr[0].time, 4.0, 0.021);  // the leans' peaks
    EXPECT_EQ(tr[1].kind, "stand_up");
    EXPECT_NEAR(tr[1].time, 10.0, 0.021);
    ASSERT_EQ(p.segments().size(), 3u);
    EXPECT_EQ(p.segments()[1].posture, Posture::kSitting);
    EXPECT_NEAR(p.Seconds()[static_cast<int>(Posture::kSitting)], 6.0, 0.05);
  }
  // Seated, a bend to the floor and back is not standing up.
  TrunkPosture bends;
  const std::vector<PostureTransition> bent = Feed(
      [](double t) { return t < 7               ? LeanAt(3, t)
                            : t >= 8 && t < 8.8 ? 75.0
                                                : 5.0; }, 12, &bends);
  ASSERT_EQ(bent.size(), 1u);
  EXPECT_EQ(bent[0].kind, "sit_down");
  // Nor is a jolt in the chair: the force swings for 0.3 s.
  TrunkPosture jolted;
  const std::vector<PostureTransition> jolt =
      Feed([](double t) { return LeanAt(3, t); }, 12, &jolted,
           [](double t) { return t >= 8 && t < 8.3; });
  ASSERT_EQ(jolt.size(), 1u);
  EXPECT_EQ(jolt[0].kind, "sit_down");
}

TEST(TrunkPosture, ALeanRightAfterSittingDownBeforeStillnessIsStandingUp) {
  // A lean at 3-4.8 s, the trunk turning (not still) until 6.5 s, and a
  // second, quick lean at 5-6 s: sat down and stood up again. The trunk is
  // still after, standing.
  TrunkPosture p;
  const std::vector<PostureTransition> tr = Feed(
      [](double t) {
        if (t >= 5 && t < 5.5) return 5 + 40 * (t - 5);
        if (t >= 5.5 && t < 6) return 25 - 40 * (t - 5.5);
        return LeanAt(3, t);
      },
      12, &p, [](double) { return false; }, [](double t) { return t >= 4.5 && t < 6.5; });
  EXPECT_TRUE(tr.empty());
  ASSERT_EQ(p.segments().size(), 1u);
  EXPECT_EQ(p.segments()[0].posture, Posture::kUpright);
}

TEST(TrunkPosture, ALeanFromWalkingOrIntoWalkingIsNoSitting) {
  // Stairs: a lean at a landing, walking up to it.
  TrunkPosture stairs;
  EXPECT_TRUE(
      Feed([](double t) { return LeanAt(3, t); }, 10, &stairs, [](double t) { return t < 3.1; })
          .empty());
  // A lean, then walking away before the trunk is still.
  TrunkPosture away;
  EXPECT_TRUE(Feed([](double t) { return LeanAt(3, t); }, 10, &away,
                   [](double t) { return t > 5.0 && t < 8; })
                  .empty());
}

TEST(TrunkPosture, SeatedThenWalkingIsUprightFromWhenTheWalkBegan) {
  TrunkPosture walks;
  const std::vector<PostureTransition> tr =
      Feed([](double t) { return LeanAt(3, t); }, 14, &walks, [](double t) { return t > 9; });
  ASSERT_EQ(tr.size(), 2u);
  EXPECT_EQ(tr[0].kind, "sit_down");
  EXPECT_EQ(tr[1].kind, "stand_up");
  EXPECT_NEAR(tr[1].time, 9.0, 0.05);  // when the force's swing reached the walking 0.10 g
}

TEST(TrunkPosture, AReachWhileSittingReclinedDoesNotDateALaterStandUp) {
  // Sitting reclined (40 degrees), a reach forward at 6-7.5 s, standing up
  // at 20 s.
  TrunkPosture p;
  const std::vector<PostureTransition> tr = Feed(
      [](double t) {
        if (t >= 6 && t < 6.7) return 40 + 20 * (t - 6);
        if (t >= 6.7 && t < 7.5) return 54 - 17.5 * (t - 6.7);
        return t < 20 ? 40.0 : 5.0;
      },
      24, &p);
  ASSERT_EQ(tr.size(), 1u);  // from no posture to sitting: nothing to name
  EXPECT_EQ(tr[0].kind, "stand_up");
  EXPECT_NEAR(tr[0].time, 20.0, 0.02);
}

TEST(TrunkPosture, AFirstPostureThatNeverLastedIsReplacedNotKeptEmpty) {
  // Tilted at first (no posture yet), a lean whose slow straightening passes
  // upright before it ends: upright is taken at 4.33 s, then the lean ends
  // and tells a sitting that began at its peak (3 s), before upright did.
  TrunkPosture p;
  const std::vector<PostureTransition> tr = Feed(
      [](double t) {
        return t < 2     ? 25.0
               : t < 3   ? 25 + 20 * (t - 2)
               : t < 3.4 ? 45 - 75 * (t - 3)
               : t < 5.9 ? 15 - 4 * (t - 3.4)
                         : 5.0;
      },
      10, &p);
  EXPECT_TRUE(tr.empty());  // from no posture, nothing to name
  ASSERT_EQ(p.segments().size(), 1u);
  EXPECT_EQ(p.segments()[0].posture, Posture::kSitting);
  EXPECT_NEAR(p.segments()[0].start, 3.0, 0.02);
  EXPECT_NEAR(p.Seconds()[static_cast<int>(Posture::kSitting)], 10 - 0.01 - 3.0, 0.02);
  EXPECT_EQ(p.Seconds()[static_cast<int>(Posture::kUpright)], 0.0);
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
