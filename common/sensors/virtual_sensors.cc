#include "common/sensors/virtual_sensors.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "common/math/rotation.h"
#include "common/sensors/orientation_filter.h"
#include "common/sensors/wiimote_constants.h"

namespace posewatch {

SensorTrack ComputeVirtualSensors(const GlobalTrack& global, double rate, const JointMap& joints,
                                  const SkeletonMapping& mapping) {
  SensorTrack out;
  out.rate = rate;
  out.frame_count = global.frame_count;
  out.frames.resize(out.frame_count);
  const int n = global.frame_count;
  const double dt = 1.0 / rate;
  const glm::dvec3 gravity = -wiimote::kStandardGravity * mapping.up;
  for (int s = 0; s < kSensorSiteCount; ++s) {
    const int j = joints.sites[s];
    // The remote's own point, so its acceleration has the lever arm's
    // tangential and centripetal parts.
    const auto pos = [&](int f) {
      return global.PointOn(std::clamp(f, 0, n - 1), j, joints.site_offsets[s]) *
             mapping.metres_per_unit;
    };
    for (int f = 0; f < n; ++f) {
      SensorReading& r = out.At(f, static_cast<SensorSite>(s));
      const glm::dquat q = global.Rotation(f, j);
      r.orientation = q;
      // Central differences inside the take, one-sided at its ends.
      const int a = std::max(f - 1, 0);
      const int b = std::min(f + 1, n - 1);
      glm::dvec3 accel(0.0);
      if (n >= 3) {
        const int c = std::clamp(f, 1, n - 2);
        accel = (pos(c + 1) - 2.0 * pos(c) + pos(c - 1)) / (dt * dt);
      }
      r.accel = glm::inverse(q) * (accel - gravity);
      if (b > a) {
        r.gyro =
            LogMap(glm::inverse(global.Rotation(a, j)) * global.Rotation(b, j)) / ((b - a) * dt);
      }
    }
  }
  return out;
}

Result<NoiseModel> ParseNoiseModel(std::string_view name) {
  if (name == "none") return NoiseModel::kNone;
  if (name == "thesis") return NoiseModel::kThesis;
  if (name == "wiimote") return NoiseModel::kWiimote;
  return Error{"unknown noise model '" + std::string(name) + "' (known: none, thesis, wiimote)"};
}

std::string_view NoiseModelName(NoiseModel model) {
  switch (model) {
    case NoiseModel::kNone:
      return "none";
    case NoiseModel::kThesis:
      return "thesis";
    case NoiseModel::kWiimote:
      return "wiimote";
  }
  return "?";
}

std::string DescribeNoiseModel(NoiseModel model) {
  using namespace wiimote;
  switch (model) {
    case NoiseModel::kNone:
      return "none: exact values";
    case NoiseModel::kThesis:
      return "thesis: uniform noise in [-0.01, 0.01] m/s^2 per accelerometer axis";
    case NoiseModel::kWiimote:
      return "wiimote: accel " + std::to_string(kAccelCountsPerG) + " counts/g, +-" +
             std::to_string(kAccelRangeG) + " g, offset error +-" +
             std::to_string(kAccelOffsetErrorCounts) + " counts, noise sd " +
             std::to_string(kAccelNoiseCounts) + " counts; gyro " +
             std::to_string(kGyroSlowCountsPerDegS) + " counts/(deg/s) slow, fast x1/" +
             std::to_string(kGyroFastRatio) + ", bias +-" + std::to_string(kGyroBiasCounts) +
             " counts, noise sd " + std::to_string(kGyroNoiseCounts) +
             " counts; orientation integrated from the gyro, tilt gain " +
             std::to_string(kOrientationTiltGain) + "/s";
  }
  return "?";
}

namespace {

double QuantizeAccel(double v, double offset, double noise) {
  using namespace wiimote;
  const double per_unit = kAccelCountsPerG / kStandardGravity;
  const double limit = kAccelRangeG * kAccelCountsPerG;
  const double counts = std::clamp(std::round(v * per_unit + offset + noise), -limit, limit);
  return counts / per_unit;
}

// MotionPlus switches each axis to fast mode when slow mode would saturate.
double QuantizeGyro(double v, double bias, double noise) {
  using namespace wiimote;
  const double slow_per_unit = kGyroSlowCountsPerDegS * 180.0 / glm::pi<double>();
  double per_unit = slow_per_unit;
  if (std::abs(v) * slow_per_unit >= kGyroHalfRangeCounts) per_unit /= kGyroFastRatio;
  const double counts = std::clamp(std::round(v * per_unit + bias + noise), -kGyroHalfRangeCounts,
                                   kGyroHalfRangeCounts - 1);
  return counts / per_unit;
}

}  // namespace

uint64_t TakeNoiseSeed(uint64_t seed, const std::string& file_name) {
  return seed * 1000003 + std::hash<std::string>{}(file_name);
}

void ApplyNoise(NoiseModel model, uint64_t seed, const glm::dvec3& up, SensorTrack* track) {
  if (model == NoiseModel::kNone) return;
  for (int s = 0; s < kSensorSiteCount; ++s) {
    // One generator per site, so a site's noise does not depend on the others.
    std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(s) + 1);
    const SensorSite site = static_cast<SensorSite>(s);
    if (model == NoiseModel::kThesis) {
      std::uniform_real_distribution<double> u(-0.01, 0.01);
      for (int f = 0; f < track->frame_count; ++f) {
        glm::dvec3& a = track->At(f, site).accel;
        for (int k = 0; k < 3; ++k) a[k] += u(rng);
      }
      continue;
    }
    using namespace wiimote;
    std::uniform_real_distribution<double> accel_offset(-kAccelOffsetErrorCounts,
                                                        kAccelOffsetErrorCounts);
    std::uniform_real_distribution<double> gyro_bias(-kGyroBiasCounts, kGyroBiasCounts);
    std::normal_distribution<double> accel_noise(0.0, kAccelNoiseCounts);
    std::normal_distribution<double> gyro_noise(0.0, kGyroNoiseCounts);
    glm::dvec3 offset, bias;
    for (int k = 0; k < 3; ++k) {
      offset[k] = accel_offset(rng);
      bias[k] = gyro_bias(rng);
    }
    OrientationFilter filter(kOrientationTiltGain, up);
    if (track->frame_count > 0) filter.Reset(track->At(0, site).orientation);
    const double dt = 1.0 / track->rate;
    for (int f = 0; f < track->frame_count; ++f) {
      SensorReading& r = track->At(f, site);
      for (int k = 0; k < 3; ++k) {
        r.accel[k] = QuantizeAccel(r.accel[k], offset[k], accel_noise(rng));
        r.gyro[k] = QuantizeGyro(r.gyro[k], bias[k], gyro_noise(rng));
      }
      r.orientation = f == 0 ? filter.orientation() : filter.Update(r.gyro, r.accel, dt);
    }
  }
}

}  // namespace posewatch
