#pragma once
// Which way the trunk points, from the remote on it: the chest remote when
// worn, else the belt's (`waist`). Falls and posture are read from it, with
// no reconstruction needed, so they work with the trunk remote alone.
//   chest  the trunk's up in the remote's frame is learned over the first
//          second, while the person stands (the capture node's T-pose rest;
//          simulated takes start upright), so it holds however the remote, or
//          a skeleton's chest joint, is oriented on the body
//   waist  the remote reports the pelvis' frame, up along +y (the capture
//          node calibrates it so, and SisFall's belt device is worn so), so
//          it is right from the first sample, even for someone lying already

#include <optional>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "common/sensors/sensor_input.h"

namespace posewatch {

struct TrunkState {
  bool valid = false;  // a trunk remote sent, and (chest) its up is learned
  SensorSite site = SensorSite::kChest;
  double tilt_deg = 0;     // the trunk's up from the world's
  glm::dvec3 up{0, 1, 0};  // the trunk's up, world frame
  glm::dvec3 accel{0.0};   // specific force, remote frame (m/s^2)
  double accel_g = 0;      // its magnitude, in g
  double gyro = 0;         // angular speed, rad/s
};

// The tilt from vertical (degrees) of the axis AXIS (in the segment's frame)
// of a segment with orientation Q.
double TiltDegrees(const glm::dquat& q, const glm::dvec3& axis, const glm::dvec3& up);

class TrunkTracker {
 public:
  explicit TrunkTracker(double reference_seconds = 1.0, glm::dvec3 up = {0, 1, 0})
      : reference_seconds_(reference_seconds), up_(up) {}

  const TrunkState& Push(const SensorInput& input);
  const TrunkState& state() const { return state_; }

 private:
  double reference_seconds_;
  glm::dvec3 up_;
  double first_time_ = -1;
  glm::dvec3 axis_sum_{0.0};  // the chest's up in its remote's frame, while learning
  std::optional<glm::dvec3> chest_axis_;
  TrunkState state_;
};

}  // namespace posewatch
