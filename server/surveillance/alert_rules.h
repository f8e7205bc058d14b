#pragma once
// The alert rules that look at the sensor stream itself, the same live and
// in posewatch-eval:
//   fall        the trunk remote's fall rule (fall_detector.h: an impact, a
//               large turn of the trunk, then stillness not upright); with
//               ankle remotes the legs must be down too (gravity in them far
//               from where it was while standing), which tells a fall from
//               bending over; confirmed (or not) by the reconstructed pose's
//               root height
//   long_lying  lying longer than allowed outside the rest window
//   inactivity  no motion at all for a long time while not lying or sitting
//   battery_low a remote reports a low battery
//   no_gyro     a remote has sent no gyro reading for a while (its MotionPlus
//               is off or missing: its orientation comes from gravity alone)
// The trunk (its tilt, from the chest or the belt remote) and the posture
// come from trunk_tracker.h and trunk_posture.h: no reconstruction needed.

#include <array>
#include <cmath>
#include <vector>

#include "common/sensors/sensor_input.h"
#include "server/surveillance/alert_event.h"
#include "server/surveillance/fall_detector.h"
#include "server/surveillance/trunk_posture.h"

namespace posewatch {

struct AlertRuleOptions {
  FallDetectorOptions fall;             // the trunk's part of the fall rule
  double fall_refractory_seconds = 10;  // after a fall alert, candidates are ignored this long
  double upright_deg = 35;              // trunk tilt below this is upright (the ankles' reference)
  // Ankle remotes (on the shins): a leg at least this far from standing.
  // With the remotes on the shins, a deep bow with a leg back tilts one 47
  // degrees (Bandai's dance-short_normal); the simulated falls are all
  // detected up to 58 and one is missed at 60 (docs/surveillance.md).
  double lying_shank_deg = 52;
  double fallen_root_height = 0.6;  // m: the reconstruction agrees below this
  double long_lying_seconds = 1800;
  int rest_start_hour = 21, rest_end_hour = 8;  // local time: lying is expected
  double inactivity_seconds = 900;
  double still_gyro = 0.1;         // rad/s on every remote
  double still_accel = 0.4;        // m/s^2 from 1 g on every remote
  double reference_seconds = 1.0;  // at the start: the chest's up is learned (trunk_tracker.h)
  // Longer than a MotionPlus restart (the kernel's hid-wiimote probing
  // switches it off; the capture node switches it on within half a second).
  double no_gyro_seconds = 3.0;
};

// One 100 Hz frame as the rules see it.
struct RuleInput {
  double time = 0;           // session seconds
  int64_t wall_time_us = 0;  // for the rest window (0: unknown, never in it)
  const SensorFrame* readings = nullptr;
  SiteMask present;
  const TrunkState* trunk = nullptr;
  Posture posture = Posture::kUnknown;
  RemoteHealth health;
  std::string label;        // the reconstruction's current action ("" if none)
  double root_height = -1;  // metres; < 0 when no pose yet
};

class AlertRules {
 public:
  explicit AlertRules(const AlertRuleOptions& options)
      : options_(options),
        fall_(options.fall),
        ankle_ring_(static_cast<size_t>(std::max(1.0, std::round(options.fall.rate)))) {
    no_gyro_since_.fill(-1);
  }

  // Appends the alerts INPUT raises to OUT.
  void Push(const RuleInput& input, std::vector<AlertEvent>* out);
  // The stream has ended (LAST: its last frame; its readings are not read):
  // falls whose impact came in its last seconds are decided now.
  void Finish(const RuleInput& last, std::vector<AlertEvent>* out);

 private:
  void Fall(const RuleInput& in, std::vector<AlertEvent>* out);
  void RaiseFall(const FallCandidate& c, const RuleInput& in, std::vector<AlertEvent>* out);
  bool InRestWindow(int64_t wall_time_us) const;

  AlertRuleOptions options_;
  FallDetector fall_;
  double last_fall_ = -1e9;
  // Gravity in each ankle remote while the trunk was upright, and each
  // one's force over the last second (a ring of a second's frames).
  std::array<glm::dvec3, 2> standing_gravity_{};
  long long ankle_frames_ = 0;
  std::vector<std::array<glm::dvec3, 2>> ankle_ring_;
  std::array<glm::dvec3, 2> ankle_sum_{};
  double lying_since_ = -1;
  bool long_lying_reported_ = false;
  double still_since_ = -1;
  bool inactivity_reported_ = false;
  SiteMask battery_reported_;
  static constexpr double kAwaySeconds = 0.5;
  std::array<double, kSensorSiteCount> no_gyro_since_;  // < 0: has gyro
  std::array<double, kSensorSiteCount> last_present_{};
  SiteMask no_gyro_reported_;
};

}  // namespace posewatch
