#include "common/sensors/virtual_sensors.h"

#include <cmath>

#include <gtest/gtest.h>

#include "common/math/rotation.h"
#include "common/motion/pose_track.h"
#include "common/sensors/wiimote_constants.h"

namespace posewatch {
namespace {

constexpr double kG = wiimote::kStandardGravity;
constexpr double kRate = 100.0;

// One joint carrying every sensor site, in metres, Y up.
struct OneJoint {
  SkeletonMapping mapping;
  JointMap joints;
  OneJoint() {
    mapping.metres_per_unit = 1.0;
    mapping.up = {0, 1, 0};
    joints.sites.fill(0);
  }
  SensorTrack Sensors(const std::function<void(double, glm::dvec3*, glm::dquat*)>& motion,
                      int frames = 50) const {
    GlobalTrack g;
    g.joint_count = 1;
    g.frame_count = frames;
    g.positions.resize(frames);
    g.rotations.resize(frames);
    for (int f = 0; f < frames; ++f) motion(f / kRate, &g.positions[f], &g.rotations[f]);
    return ComputeVirtualSensors(g, kRate, joints, mapping);
  }
};

void ExpectNear(const glm::dvec3& a, const glm::dvec3& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

TEST(VirtualSensors, StaticPoseReadsOneGOppositeGravity) {
  const glm::dquat tilt = glm::angleAxis(0.7, glm::normalize(glm::dvec3(1, 2, -1)));
  const SensorTrack t = OneJoint().Sensors([&](double, glm::dvec3* p, glm::dquat* q) {
    *p = {0.3, 1.1, -2};
    *q = tilt;
  });
  for (int f = 0; f < t.frame_count; ++f) {
    const SensorReading& r = t.At(f, SensorSite::kChest);
    ExpectNear(r.accel, glm::inverse(tilt) * glm::dvec3(0, kG, 0), 1e-9);
    EXPECT_NEAR(glm::length(r.accel), kG, 1e-9);
    ExpectNear(r.gyro, {0, 0, 0}, 1e-9);
  }
}

TEST(VirtualSensors, ConstantSpinReadsItsRate) {
  const glm::dquat start = glm::angleAxis(0.4, glm::dvec3(0, 0, 1));
  const glm::dvec3 axis = glm::normalize(glm::dvec3(1, 1, 0));
  const double rate = 3.0;  // rad/s
  const SensorTrack t = OneJoint().Sensors([&](double time, glm::dvec3* p, glm::dquat* q) {
    *p = {0, 1, 0};
    *q = start * glm::angleAxis(rate * time, axis);  // about the sensor's own axis
  });
  for (int f = 0; f < t.frame_count; ++f) {
    ExpectNear(t.At(f, SensorSite::kLeftWrist).gyro, rate * axis, 1e-9);
  }
}

TEST(VirtualSensors, FreeFallReadsZero) {
  const glm::dquat q0 = glm::angleAxis(1.0, glm::dvec3(0, 1, 0));
  const SensorTrack t = OneJoint().Sensors([&](double time, glm::dvec3* p, glm::dquat* q) {
    *p = glm::dvec3(0.5 * time, 10 + 2 * time - 0.5 * kG * time * time, 0);
    *q = q0;
  });
  for (int f = 0; f < t.frame_count; ++f) {
    ExpectNear(t.At(f, SensorSite::kRightAnkle).accel, {0, 0, 0}, 1e-6);
  }
}

TEST(VirtualSensors, AccelerationIsInTheSensorFrame) {
  // Accelerating along world +x at 2 m/s^2 while turned 90 degrees about y.
  const glm::dquat q0 = glm::angleAxis(glm::half_pi<double>(), glm::dvec3(0, 1, 0));
  const SensorTrack t = OneJoint().Sensors([&](double time, glm::dvec3* p, glm::dquat* q) {
    *p = glm::dvec3(time * time, 0, 0);
    *q = q0;
  });
  // World +x is the sensor's +z after turning 90 degrees about y.
  ExpectNear(t.At(10, SensorSite::kChest).accel, {0, kG, 2.0}, 1e-6);
}

TEST(VirtualSensors, ResamplingKeepsSineAmplitude) {
  // A joint swinging 30 degrees at 1.3 Hz, recorded at 60 Hz, resampled to 100 Hz.
  PoseTrack track;
  track.frame_rate = 60;
  track.joint_count = 1;
  track.frame_count = 240;
  const double amplitude = glm::radians(30.0);
  for (int f = 0; f < track.frame_count; ++f) {
    const double s = std::sin(2 * glm::pi<double>() * 1.3 * f / 60.0);
    track.rotations.push_back(glm::angleAxis(amplitude * s, glm::dvec3(1, 0, 0)));
    track.translations.push_back({0.2 * s, 0, 0});
  }
  const PoseTrack out = Resample(track, 100);
  EXPECT_EQ(out.frame_count, 399);  // 239/60 s at 100 Hz, both ends included
  double max_angle = 0, max_x = 0;
  for (int f = 0; f < out.frame_count; ++f) {
    max_angle = std::max(max_angle, glm::length(LogMap(out.rotations[f])));
    max_x = std::max(max_x, out.translations[f].x);
  }
  EXPECT_NEAR(max_angle / amplitude, 1.0, 0.01);
  EXPECT_NEAR(max_x / 0.2, 1.0, 0.01);
}

SensorTrack Walking() {
  return OneJoint().Sensors(
      [](double t, glm::dvec3* p, glm::dquat* q) {
        *p = glm::dvec3(t, 1 + 0.05 * std::sin(6 * t), 0);
        *q = glm::angleAxis(0.5 * std::sin(3 * t), glm::dvec3(0, 0, 1));
      },
      500);
}

TEST(NoiseModels, DeterministicPerSeed) {
  for (NoiseModel model : {NoiseModel::kThesis, NoiseModel::kWiimote}) {
    SensorTrack a = Walking(), b = Walking(), c = Walking();
    ApplyNoise(model, 1, {0, 1, 0}, &a);
    ApplyNoise(model, 1, {0, 1, 0}, &b);
    ApplyNoise(model, 2, {0, 1, 0}, &c);
    int differ = 0;
    for (int f = 0; f < a.frame_count; ++f) {
      for (int s = 0; s < kSensorSiteCount; ++s) {
        ASSERT_EQ(a.frames[f][s].accel, b.frames[f][s].accel);
        ASSERT_EQ(a.frames[f][s].gyro, b.frames[f][s].gyro);
        differ += a.frames[f][s].accel != c.frames[f][s].accel;
      }
    }
    EXPECT_GT(differ, a.frame_count * kSensorSiteCount / 2) << NoiseModelName(model);
  }
}

TEST(NoiseModels, ThesisNoiseIsUniformWithinOneCentimetrePerSecondSquared) {
  const SensorTrack clean = Walking();
  SensorTrack noisy = clean;
  ApplyNoise(NoiseModel::kThesis, 5, {0, 1, 0}, &noisy);
  double max_err = 0;
  for (int f = 0; f < clean.frame_count; ++f) {
    for (int s = 0; s < kSensorSiteCount; ++s) {
      const glm::dvec3 d = noisy.frames[f][s].accel - clean.frames[f][s].accel;
      max_err = std::max({max_err, std::abs(d.x), std::abs(d.y), std::abs(d.z)});
      ASSERT_EQ(noisy.frames[f][s].gyro, clean.frames[f][s].gyro);
    }
  }
  EXPECT_LE(max_err, 0.01);
  EXPECT_GT(max_err, 0.009);
}

TEST(NoiseModels, WiimoteQuantisesToCountsAndDrifts) {
  const SensorTrack clean = Walking();
  SensorTrack noisy = clean;
  ApplyNoise(NoiseModel::kWiimote, 3, {0, 1, 0}, &noisy);
  const double accel_step = kG / wiimote::kAccelCountsPerG;
  const double gyro_step = glm::radians(1.0 / wiimote::kGyroSlowCountsPerDegS);
  double accel_err = 0, yaw_drift = 0;
  for (int f = 0; f < clean.frame_count; ++f) {
    const SensorReading& r = noisy.At(f, SensorSite::kChest);
    const SensorReading& truth = clean.At(f, SensorSite::kChest);
    for (int k = 0; k < 3; ++k) {
      const double counts = r.accel[k] / accel_step;
      ASSERT_NEAR(counts, std::round(counts), 1e-6);
      const double gyro_counts = r.gyro[k] / gyro_step;
      ASSERT_NEAR(gyro_counts, std::round(gyro_counts), 1e-6);
    }
    accel_err = std::max(accel_err, glm::length(r.accel - truth.accel));
    yaw_drift = AngleBetween(r.orientation, truth.orientation);
  }
  // A few counts of offset and noise: well under 1 m/s^2, far above zero.
  EXPECT_GT(accel_err, 0.1);
  EXPECT_LT(accel_err, 1.5);
  // Orientation comes from integrating the noisy gyro: it drifts, but slowly.
  EXPECT_GT(yaw_drift, 1e-4);
  EXPECT_LT(yaw_drift, glm::radians(10.0));
}

TEST(NoiseModels, WiimoteSaturatesAtItsRange) {
  SensorTrack t = OneJoint().Sensors([](double time, glm::dvec3* p, glm::dquat* q) {
    *p = glm::dvec3(50 * time * time, 0, 0);  // 100 m/s^2 along x
    *q = glm::dquat(1, 0, 0, 0);
  });
  ApplyNoise(NoiseModel::kWiimote, 1, {0, 1, 0}, &t);
  EXPECT_NEAR(t.At(10, SensorSite::kChest).accel.x, wiimote::kAccelRangeG * kG, 1e-9);
}

TEST(NoiseModels, ParsesNames) {
  EXPECT_TRUE(ParseNoiseModel("wiimote"));
  Result<NoiseModel> bad = ParseNoiseModel("loud");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "unknown noise model 'loud' (known: none, thesis, wiimote)");
}

// A remote 0.4 m out on a segment that turns about its fixed joint with
// angular velocity w = a t: the rigid body's acceleration at the remote is
// the tangential dw/dt x r plus the centripetal w x (w x r).
TEST(VirtualSensors, ARemoteOffTheJointFeelsTheLeverArm) {
  OneJoint body;
  const glm::dvec3 r(0.4, 0, 0);  // in the segment's frame
  body.joints.site_offsets.fill(r);
  const glm::dvec3 axis(0, 0, 1);
  const double a = 2.0;  // rad/s^2
  const int frames = 200;
  const SensorTrack t = body.Sensors(
      [&](double time, glm::dvec3* p, glm::dquat* q) {
        *p = {0, 1, 0};
        *q = glm::angleAxis(0.5 * a * time * time, axis);
      },
      frames);
  for (int f = 1; f + 1 < frames; ++f) {
    const double time = f / kRate;
    const glm::dquat q = glm::angleAxis(0.5 * a * time * time, axis);
    const glm::dvec3 w = a * time * axis, dw = a * axis, rw = q * r;
    const glm::dvec3 rigid = glm::cross(dw, rw) + glm::cross(w, glm::cross(w, rw));
    const glm::dvec3 expected = glm::inverse(q) * (rigid + glm::dvec3(0, kG, 0));
    // Central differences of the path: O(dt^2 w^4 r) off at these rates.
    ExpectNear(t.At(f, SensorSite::kLeftAnkle).accel, expected, 2e-3 * (1 + glm::dot(w, w)));
    // The remote turns with its segment wherever it sits on it.
    ExpectNear(t.At(f, SensorSite::kLeftAnkle).gyro, w, 1e-6 + 1e-2 * a / kRate);
  }
  // At the joint itself the same motion reads gravity alone.
  body.joints.site_offsets.fill(glm::dvec3(0.0));
  const SensorTrack at_joint = body.Sensors(
      [&](double time, glm::dvec3* p, glm::dquat* q) {
        *p = {0, 1, 0};
        *q = glm::angleAxis(0.5 * a * time * time, axis);
      },
      frames);
  const glm::dquat q = at_joint.At(100, SensorSite::kLeftAnkle).orientation;
  ExpectNear(at_joint.At(100, SensorSite::kLeftAnkle).accel, glm::inverse(q) * glm::dvec3(0, kG, 0),
             1e-6);
}

}  // namespace
}  // namespace posewatch
