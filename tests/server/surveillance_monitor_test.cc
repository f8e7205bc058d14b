#include "server/surveillance/surveillance_monitor.h"

#include <gtest/gtest.h>

#include <glm/gtc/quaternion.hpp>

#include "common/sensors/wiimote_constants.h"
#include "server/database/action_labels.h"

namespace posewatch {
namespace {

constexpr double kG = wiimote::kStandardGravity;
const int kWaist = static_cast<int>(SensorSite::kWaist);

PoseFrame Standing(double time) {
  PoseFrame p;
  p.time = time;
  p.root_position = {0, 1.0, 0};
  p.rotations.assign(3, glm::dquat(1, 0, 0, 0));
  return p;
}

// A belt remote alone: the trunk tilted TILT degrees (forward), walking (a
// heel strike every 0.55 s) or still; a trunk pose every third frame.
void Belt(SurveillanceMonitor* m, double from, double to, double tilt, bool walking) {
  SensorInput in;
  in.present.set(kWaist);
  const glm::dquat q = glm::angleAxis(glm::radians(tilt), glm::dvec3(1, 0, 0));
  std::vector<AlertEvent> alerts;
  for (double t = from; t < to; t += 0.01) {
    in.time = t;
    const double phase = std::fmod(t, 0.55);
    const double g = walking ? (phase < 0.05 ? 1.5 : phase < 0.3 ? 0.85 : 1.0) : 1.0;
    in.readings[kWaist] = {glm::inverse(q) * glm::dvec3(0, g * kG, 0), glm::dvec3(0.0), q};
    (void)m->PushFrame(in, 0, {}, &alerts);
    if (std::lround(t * 100) % 3 == 0) {
      PoseFrame p = Standing(t);
      (void)m->PushTrunkPose(&p);
    }
  }
  EXPECT_TRUE(alerts.empty());
}

const std::string& Label(const PoseFrame& p) {
  return ActionLabels()[p.label];
}

TEST(SurveillanceMonitor, TheBeltAloneWalksCountsStepsAndLiesDown) {
  SurveillanceMonitor m({}, ActionLabels());
  Belt(&m, 0, 11, 3, true);
  PoseFrame walk = Standing(11);
  (void)m.PushTrunkPose(&walk);
  EXPECT_EQ(Label(walk), "walk");
  EXPECT_NEAR(walk.root_position.y, 1.0, 1e-9);
  // About one step per 0.55 s while walking (the first seconds are no gait yet).
  EXPECT_NEAR(m.timeline().Summarize().steps + 0.0, 10 / 0.55, 3);
  EXPECT_GT(m.timeline().Summarize().walking_seconds, 8);
  Belt(&m, 11, 16, 88, false);
  PoseFrame lying = Standing(16);
  (void)m.PushTrunkPose(&lying);
  EXPECT_EQ(Label(lying), "lie");
  EXPECT_LT(lying.root_position.y, 0.3);
  // The root is tipped as the trunk is: its up now points along the floor.
  EXPECT_LT(std::abs((lying.rotations[0] * glm::dvec3(0, 1, 0)).y), 0.1);
  EXPECT_EQ(m.posture().current(), Posture::kLying);
  const int steps = m.timeline().Summarize().steps;
  Belt(&m, 16, 20, 3, false);  // standing still: no gait, no steps
  PoseFrame still = Standing(20);
  (void)m.PushTrunkPose(&still);
  EXPECT_EQ(Label(still), "other");
  EXPECT_EQ(m.timeline().Summarize().steps, steps);
}

}  // namespace
}  // namespace posewatch
