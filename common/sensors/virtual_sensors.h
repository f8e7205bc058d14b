#pragma once
// Virtual inertial sensors from a take: what a remote at each sensor site
// would measure. Accelerometer: specific force a - g in the sensor frame
// (m/s^2, gravity included); gyroscope: angular velocity in the sensor frame
// (rad/s); orientation: the global rotation of the segment the remote is
// strapped to. The remote sits where the mapping places it on that segment.

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "common/sensors/sensor_sites.h"
#include "common/skeleton/forward_kinematics.h"
#include "common/skeleton/skeleton_mapping.h"
#include "common/util/result.h"

namespace posewatch {

struct SensorReading {
  glm::dvec3 accel{0.0};
  glm::dvec3 gyro{0.0};
  glm::dquat orientation{1, 0, 0, 0};
};

// One frame of readings of every site.
using SensorFrame = std::array<SensorReading, kSensorSiteCount>;

struct SensorTrack {
  double rate = 0.0;
  int frame_count = 0;
  std::vector<SensorFrame> frames;

  const SensorReading& At(int f, SensorSite s) const { return frames[f][static_cast<int>(s)]; }
  SensorReading& At(int f, SensorSite s) { return frames[f][static_cast<int>(s)]; }
};

// GLOBAL must already be at the wanted rate (see Resample). Positions are
// converted to metres with the mapping's unit.
SensorTrack ComputeVirtualSensors(const GlobalTrack& global, double rate, const JointMap& joints,
                                  const SkeletonMapping& mapping);

enum class NoiseModel { kNone, kThesis, kWiimote };
Result<NoiseModel> ParseNoiseModel(std::string_view name);
std::string_view NoiseModelName(NoiseModel model);
// The constants of a model, as the reports print them.
std::string DescribeNoiseModel(NoiseModel model);

// The noise seed of one take: from the run's SEED and the take's file name,
// so adding a take leaves the others' noise alone. The evaluation and the
// simulated capture node use it, so both see the same sensors for a take.
uint64_t TakeNoiseSeed(uint64_t seed, const std::string& file_name);

// Adds the model's noise to TRACK in place. Deterministic for a given SEED.
void ApplyNoise(NoiseModel model, uint64_t seed, const glm::dvec3& up, SensorTrack* track);

}  // namespace posewatch
