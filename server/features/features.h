#pragma once
// Search features: what the kd-tree compares between the live sensor stream
// and the database. The same code builds the database's features and the
// live query, so both see exactly the same numbers.
//
//   acc       accelerations of every worn remote over the last M frames (thesis)
//   acc+gyro  + the MotionPlus angular velocities over the same window
//   acc+ori   + each remote's orientation relative to the chest remote (or the
//             first remote of the set when no chest is worn), current frame
//
// Everything is in the sensors' own frames, so the features do not depend on
// which way the person faces.

#include <array>
#include <span>
#include <string>
#include <string_view>

#include "common/sensors/sensor_sites.h"
#include "common/sensors/virtual_sensors.h"
#include "common/util/result.h"

namespace posewatch {

enum class FeatureSet { kAcc, kAccGyro, kAccOri };
Result<FeatureSet> ParseFeatureSet(std::string_view name);
std::string_view FeatureSetName(FeatureSet set);

struct FeatureLayout {
  SensorSet sensors;
  FeatureSet set = FeatureSet::kAcc;
  int window = 4;  // M: frames of accelerations (and gyros) per feature
  // Scales that make the parts comparable in one Euclidean distance.
  float accel_scale = 1.0f;    // per m/s^2
  float gyro_scale = 1.0f;     // per rad/s
  float orient_scale = 20.0f;  // per unit of rotation-matrix column

  int Dimension() const;
};

// WINDOW holds the last layout.window frames, oldest first. Writes
// layout.Dimension() values to OUT. Allocates nothing.
void ComputeFeature(const FeatureLayout& layout, std::span<const SensorFrame* const> window,
                    std::span<float> out);

// The feature of FRAME of a recorded track (FRAME >= layout.window - 1).
void ComputeTrackFeature(const FeatureLayout& layout, const SensorTrack& track, int frame,
                         std::span<float> out);

}  // namespace posewatch
