#include "common/math/rotation.h"

#include <random>

#include <gtest/gtest.h>

#include "common/motion/pose_track.h"

namespace posewatch {
namespace {

using C = Channel;

TEST(Rotation, ChannelsApplyInFileOrder) {
  // "Zrotation Xrotation": Rz(90) * Rx(90) maps y to z, then z stays... check on a vector.
  const std::vector<Channel> ch = {C::kZrotation, C::kXrotation};
  const std::vector<double> v = {90, 90};
  const glm::dquat q = RotationFromChannels(ch, v);
  // Rx(90) takes y to z; Rz(90) leaves z alone.
  const glm::dvec3 r = q * glm::dvec3(0, 1, 0);
  EXPECT_NEAR(r.x, 0, 1e-12);
  EXPECT_NEAR(r.y, 0, 1e-12);
  EXPECT_NEAR(r.z, 1, 1e-12);
}

TEST(Rotation, ChannelsFromRotationInvertsEveryOrder) {
  const std::vector<std::vector<Channel>> orders = {
      {C::kXrotation, C::kYrotation, C::kZrotation},
      {C::kXrotation, C::kZrotation, C::kYrotation},
      {C::kYrotation, C::kXrotation, C::kZrotation},
      {C::kYrotation, C::kZrotation, C::kXrotation},
      {C::kZrotation, C::kXrotation, C::kYrotation},
      {C::kZrotation, C::kYrotation, C::kXrotation},
      {C::kXposition, C::kYposition, C::kZposition, C::kZrotation, C::kXrotation, C::kYrotation}};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-179, 179);
  for (const auto& order : orders) {
    for (int i = 0; i < 200; ++i) {
      std::vector<double> values(order.size(), 0.0);
      for (size_t c = 0; c < order.size(); ++c) {
        if (IsRotation(order[c])) values[c] = angle(rng);
      }
      const glm::dquat q = RotationFromChannels(order, values);
      std::vector<double> back(order.size(), 0.0);
      ChannelsFromRotation(order, q, back);
      const glm::dquat q2 = RotationFromChannels(order, back);
      EXPECT_LT(AngleBetween(q, q2), 1e-9);
    }
  }
}

TEST(Rotation, LogAndExpAreInverse) {
  const glm::dvec3 r(0.3, -1.2, 0.7);
  EXPECT_LT(glm::length(LogMap(ExpMap(r)) - r), 1e-12);
  EXPECT_LT(glm::length(LogMap(glm::dquat(1, 0, 0, 0))), 1e-15);
  // The shorter way round, whichever sign the quaternion has.
  EXPECT_LT(glm::length(LogMap(-ExpMap(r)) - r), 1e-12);
}

TEST(Rotation, HeadingRotationIsAboutUp) {
  const glm::dvec3 up(0, 1, 0);
  const glm::dquat h = HeadingRotation({0, 0, 1}, {1, 0.5, 0}, up);
  const glm::dvec3 r = h * glm::dvec3(0, 0, 1);
  EXPECT_NEAR(r.x, 1, 1e-12);
  EXPECT_NEAR(r.z, 0, 1e-12);
  EXPECT_NEAR(glm::length(h * up - up), 0, 1e-12);
}

}  // namespace
}  // namespace posewatch

namespace posewatch {
namespace {

TEST(Rotation, TwistIsTheTurnAboutTheAxis) {
  const glm::dvec3 up(0, 1, 0);
  const glm::dquat q = glm::angleAxis(0.8, up) * glm::angleAxis(0.3, glm::dvec3(1, 0, 0));
  EXPECT_NEAR(TwistAngle(glm::angleAxis(0.8, up), up), 0.8, 1e-12);
  // Tilt about a horizontal axis carries no twist about up; heading survives a tilt.
  EXPECT_NEAR(TwistAngle(glm::angleAxis(0.3, glm::dvec3(1, 0, 0)), up), 0.0, 1e-12);
  EXPECT_NEAR(TwistAngle(q, up), 0.8, 0.05);
  EXPECT_LT(glm::length(glm::dvec3(Twist(q, up).x, 0, Twist(q, up).z)), 1e-12);
}

}  // namespace
}  // namespace posewatch
