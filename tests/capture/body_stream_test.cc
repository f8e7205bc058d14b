#include "capture_node/body/body_stream.h"

#include <gtest/gtest.h>

#include <glm/gtx/quaternion.hpp>

namespace posewatch {
namespace {

TEST(BodyStream, RestPeriodGivesBiasAndAlignment) {
  BodyStreamOptions o;
  o.rest_seconds = 1.0;
  BodyStream body(o);
  // A remote strapped on tilted: gravity reads along its x axis; its gyro has a bias.
  const glm::dvec3 accel(9.81, 0, 0), bias(0.02, -0.01, 0.03);
  std::optional<SensorReading> r;
  int t = 0;
  for (; t <= 100; ++t) r = body.Push(t * 0.01, accel, bias);
  EXPECT_TRUE(body.calibrated());
  EXPECT_FALSE(r);
  EXPECT_NEAR(glm::length(body.gyro_bias() - bias), 0, 1e-12);
  // At rest after calibration: gravity along the segment's up, no rotation.
  for (int i = 0; i < 100; ++i, ++t) r = body.Push(t * 0.01, accel, bias);
  ASSERT_TRUE(r);
  EXPECT_NEAR(r->accel.y, 9.81, 1e-6);
  EXPECT_NEAR(glm::length(r->gyro), 0, 1e-9);
  EXPECT_NEAR(std::abs(r->orientation.w), 1, 1e-6);
  // A turn about the segment's up axis integrates into the orientation.
  const glm::dvec3 spin_sensor = glm::inverse(body.mount()) * glm::dvec3(0, 1, 0);
  for (int i = 0; i < 50; ++i, ++t) r = body.Push(t * 0.01, accel, bias + spin_sensor);
  EXPECT_NEAR(glm::angle(r->orientation), 0.5, 0.02);
}

TEST(BodyStream, MovingDuringTheRestStartsItAgain) {
  BodyStreamOptions o;
  o.rest_seconds = 0.5;
  BodyStream body(o);
  for (int t = 0; t < 30; ++t) (void)body.Push(t * 0.01, {0, 9.81, 0}, {0, 0, 0});
  (void)body.Push(0.30, {0, 9.81, 0}, {2.0, 0, 0});  // a wave
  EXPECT_EQ(body.restarts(), 1);
  for (int t = 31; t < 60; ++t) (void)body.Push(t * 0.01, {0, 9.81, 0}, {0, 0, 0});
  EXPECT_FALSE(body.calibrated());  // 0.5 s of rest counted from the wave
  for (int t = 60; t < 90; ++t) (void)body.Push(t * 0.01, {0, 9.81, 0}, {0, 0, 0});
  EXPECT_TRUE(body.calibrated());
}

}  // namespace
}  // namespace posewatch
