#include "server/surveillance/fall_detector.h"

#include <functional>

#include <gtest/gtest.h>

#include <glm/gtc/quaternion.hpp>

namespace posewatch {
namespace {

constexpr double kRate = 100;

struct Trace {
  std::function<double(double)> tilt;                                // degrees, forward
  std::function<double(double)> force = [](double) { return 1.0; };  // g
  std::function<double(double)> gyro = [](double) { return 0.0; };   // rad/s
};

std::vector<FallCandidate> Detect(const Trace& tr, double seconds, FallDetectorOptions o = {}) {
  FallDetector d(o);
  std::vector<FallCandidate> out;
  for (int f = 0; f < static_cast<int>(seconds * kRate); ++f) {
    const double t = f / kRate;
    TrunkState s;
    s.valid = true;
    s.tilt_deg = tr.tilt(t);
    s.up = glm::angleAxis(glm::radians(s.tilt_deg), glm::dvec3(1, 0, 0)) * glm::dvec3(0, 1, 0);
    s.accel_g = tr.force(t);
    s.gyro = tr.gyro(t);
    if (auto c = d.Push(t, s)) out.push_back(*c);
  }
  return out;
}

std::function<double(double)> Topple(double start, double duration, double to) {
  return [=](double t) {
    return t < start ? 3.0 : 3.0 + (to - 3.0) * std::min(1.0, (t - start) / duration);
  };
}
std::function<double(double)> Spike(double at, double g) {
  return [=](double t) { return std::abs(t - at) < 0.015 ? g : 1.0; };
}
int Falls(const std::vector<FallCandidate>& c) {
  int n = 0;
  for (const FallCandidate& x : c) n += x.fall;
  return n;
}

TEST(FallDetector, AnImpactThenLyingStillIsAFallDecidedTwoAndAHalfSecondsLater) {
  const std::vector<FallCandidate> c = Detect({Topple(3, 0.8, 85), Spike(3.8, 3.5)}, 10);
  ASSERT_EQ(Falls(c), 1);
  const FallCandidate& f = c[0];
  EXPECT_NEAR(f.impact_time, 3.8, 0.011);
  EXPECT_NEAR(f.impact_g, 3.5, 1e-9);
  EXPECT_NEAR(f.tilt_after_deg, 85, 0.5);
  EXPECT_GT(f.max_change_deg, 80);
}

TEST(FallDetector, ASoftLieDownAStumbleOrAFallThatEndsMovingIsNot) {
  // Lying down on a bed: the same turn, an impact below the candidate's.
  EXPECT_EQ(Falls(Detect({Topple(3, 1.5, 85), Spike(4.5, 1.7)}, 10)), 0);
  // A stumble: a hard jolt, the trunk stays upright.
  EXPECT_EQ(Falls(Detect({[](double) { return 5.0; }, Spike(4, 4.0)}, 10)), 0);
  // Down, but rolling on (the trunk keeps rotating).
  EXPECT_EQ(
      Falls(Detect(
          {Topple(3, 0.8, 85), Spike(3.8, 3.5), [](double t) { return t > 4 ? 2.0 : 0.0; }}, 10)),
      0);
  // A hard sit into a chair: a strong impact, but it ends upright.
  EXPECT_EQ(Falls(Detect({Topple(3, 0.6, 25), Spike(3.6, 3.0)}, 10)), 0);
}

TEST(FallDetector, AStrongImpactEndingReclinedIsAFall) {
  // Backwards out of a chair, ending half-reclined (60 degrees): the strong clause.
  EXPECT_EQ(Falls(Detect({Topple(3, 0.5, 60), Spike(3.5, 3.2)}, 10)), 1);
  // The same turn after a soft impact is not.
  EXPECT_EQ(Falls(Detect({Topple(3, 0.5, 60), Spike(3.5, 2.2)}, 10)), 0);
}

TEST(FallDetector, AFallJustAfterTheStreamBeganIsStillAFall) {
  // The trunk is known from 0 s; the fall starts at once, the impact at 0.3 s.
  EXPECT_EQ(Falls(Detect({Topple(0, 0.3, 85), Spike(0.3, 3.5)}, 6)), 1);
}

TEST(FallDetector, AFallJustBeforeTheStreamEndsIsDecidedWhenItEnds) {
  // A fall, the impact at 3.8 s, and the stream ends FRAMES in.
  const auto decided = [](int frames) {
    FallDetector d;
    std::vector<FallCandidate> out;
    for (int f = 0; f < frames; ++f) {
      const double t = f / kRate;
      TrunkState s;
      s.valid = true;
      s.tilt_deg = Topple(3, 0.8, 85)(t);
      s.up = glm::angleAxis(glm::radians(s.tilt_deg), glm::dvec3(1, 0, 0)) * glm::dvec3(0, 1, 0);
      s.accel_g = Spike(3.8, 3.5)(t);
      if (auto c = d.Push(t, s)) out.push_back(*c);
    }
    EXPECT_TRUE(out.empty()) << "not 2.5 s after the impact yet";
    d.Finish(&out);
    return Falls(out);
  };
  EXPECT_EQ(decided(600), 1) << "2.2 s after the impact";
  EXPECT_EQ(decided(480), 0) << "1 s after: not known to have settled";
}

TEST(FallDetector, EachPeakIsACandidateOfItsOwn) {
  // Bouncing: the second peak is no peak (the first is as high, before it);
  // the third, lying already, is a fall again (AlertRules makes it one alert).
  const Trace tr{Topple(3, 0.8, 85), [](double t) {
                   for (double at : {3.8, 4.3, 6.5})
                     if (std::abs(t - at) < 0.015) return 3.0;
                   return 1.0;
                 }};
  const std::vector<FallCandidate> c = Detect(tr, 12);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_NEAR(c[0].impact_time, 3.8, 0.011);
  EXPECT_NEAR(c[1].impact_time, 6.5, 0.011);
  EXPECT_EQ(Falls(c), 2);
}

}  // namespace
}  // namespace posewatch
