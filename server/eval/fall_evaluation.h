#pragma once
// How the fall alert does on falls made from real takes (fall_simulation.h):
// every take x direction x duration, through the `wiimote` noise model, the
// reconstruction and the live alert rules. A fall is detected when a fall
// alert comes between the start of the fall and 3 s after the impact.

#include "server/eval/evaluation.h"
#include "server/eval/fall_simulation.h"

namespace posewatch {

struct FallEvalOptions {
  std::vector<std::filesystem::path> tests;
  std::vector<double> directions_deg = {0, 90, 180, 270};  // relative to the person's heading
  std::vector<double> durations_s = {0.5, 1.0, 1.5};
  double start_fraction = 0.5;   // the fall starts this far into the take
  double detect_within_s = 3.0;  // the fall rule decides 2.5 s after the impact
  ReconstructorOptions reconstructor;
  AlertRuleOptions alert_rules;
  NoiseModel noise = NoiseModel::kWiimote;
  double rate = 100;
  uint64_t seed = 1;
};

struct FallTrial {
  std::string take;
  double direction_deg = 0, duration_s = 0;
  double start_s = 0, impact_s = 0;
  bool detected = false;
  double alert_s = -1, time_to_alert_s = -1;  // after the impact
  bool confirmed_by_pose = false;
  int early_alarms = 0;  // fall alerts before the fall began (false alarms)
};

struct FallReport {
  std::vector<FallTrial> trials;
  int detected = 0, missed = 0, early_alarms = 0;
  double max_time_to_alert_s = 0, mean_time_to_alert_s = 0;
};

Result<FallReport> EvaluateFalls(const MotionDatabase& db, const FallEvalOptions& options);

}  // namespace posewatch
