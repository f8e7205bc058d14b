#pragma once
// The alert rules that look at the sensor stream itself, the same live and
// in posewatch-eval:
//   fall        a large impact on the chest accelerometer together with the
//               trunk going from upright to near horizontal within a second
//               or so, then lying: the trunk stays down and nearly still, and
//               the legs are down too (gravity in the ankle remotes far from
//               where it was while standing), which tells a fall from bending
//               over; confirmed (or not) by the reconstructed pose's
//               root height
//   long_lying  lying longer than allowed outside the rest window
//   inactivity  no motion at all for a long time while not lying or sitting
//   battery_low a remote reports a low battery
// Trunk tilt comes from the chest remote's orientation alone (no
// reconstruction needed): the angle between the trunk's up and the world's,
// where the trunk's up in the remote's frame is learned over the first
// second of the stream, when the person stands (the capture node's T-pose
// rest; for simulated takes, their start). So it holds however the remote
// (or a skeleton's chest joint) is oriented on the body.

#include <deque>
#include <optional>

#include "server/reconstruction/sensor_aligner.h"
#include "server/surveillance/alert_event.h"

namespace posewatch {

struct AlertRuleOptions {
  double impact_g = 2.0;            // chest specific force, in g
  double upright_deg = 35;          // trunk tilt below this is upright
  double horizontal_deg = 60;       // above this is lying
  double fall_seconds = 1.5;        // upright to horizontal at most this fast
  double impact_window = 0.5;       // s: impact this close to reaching horizontal
  double lying_confirm = 0.8;       // s lying after reaching horizontal
  double lying_max_gyro = 1.0;      // rad/s: the trunk's mean rotation while lying (not rolling on)
  double lying_shank_deg = 45;      // ankle remotes: a leg at least this far from standing
  double fallen_root_height = 0.6;  // m: the reconstruction agrees below this
  double long_lying_seconds = 1800;
  int rest_start_hour = 21, rest_end_hour = 8;  // local time: lying is expected
  double inactivity_seconds = 900;
  double still_gyro = 0.1;         // rad/s on every remote
  double still_accel = 0.4;        // m/s^2 from 1 g on every remote
  double reference_seconds = 1.0;  // at the start: the trunk's up is learned
};

// One 100 Hz frame as the rules see it.
struct RuleInput {
  double time = 0;           // session seconds
  int64_t wall_time_us = 0;  // for the rest window (0: unknown, never in it)
  const SensorFrame* readings = nullptr;
  SiteMask present;
  SiteMask battery_low;
  std::string label;        // the reconstruction's current action ("" if none)
  double root_height = -1;  // metres; < 0 when no pose yet
};

// The tilt from vertical (degrees) of the axis AXIS (in the segment's frame)
// of a segment with orientation Q.
double TiltDegrees(const glm::dquat& q, const glm::dvec3& axis, const glm::dvec3& up);

class AlertRules {
 public:
  explicit AlertRules(const AlertRuleOptions& options, glm::dvec3 up = {0, 1, 0})
      : options_(options), up_(up) {}

  // Appends the alerts INPUT raises to OUT.
  void Push(const RuleInput& input, std::vector<AlertEvent>* out);

 private:
  void Fall(const RuleInput& in, double tilt, double accel_g, std::vector<AlertEvent>* out);
  bool InRestWindow(int64_t wall_time_us) const;

  AlertRuleOptions options_;
  glm::dvec3 up_;
  double last_upright_ = -1e9;
  glm::dvec3 trunk_axis_sum_{0.0};  // the trunk's up in the chest remote's frame, while learning
  std::optional<glm::dvec3> trunk_axis_;
  double first_time_ = -1;
  struct Peak {
    double time, g;
  };
  std::deque<Peak> impacts_;  // recent chest peaks above the threshold
  std::optional<double> horizontal_since_;
  double fall_onset_ = 0;
  glm::dvec3 lying_gyro_sum_{0.0};
  std::array<glm::dvec3, 2> ankle_accel_sum_{};
  // Gravity in each ankle remote's frame while the trunk was upright: what
  // "legs vertical" reads, whatever way the remote is strapped on.
  std::array<glm::dvec3, 2> standing_gravity_{};
  int lying_frames_ = 0;
  bool fall_reported_ = false;
  double max_tilt_before_ = 0;
  double lying_since_ = -1;
  bool long_lying_reported_ = false;
  double still_since_ = -1;
  bool inactivity_reported_ = false;
  SiteMask battery_reported_;
};

}  // namespace posewatch
