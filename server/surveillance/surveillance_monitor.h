#pragma once
// The surveillance of one person's stream: the alert rules over every
// sensor frame, and the activity timeline over every reconstructed pose.
// The live session and posewatch-eval both drive it, so alerting is measured
// exactly as it runs.

#include <string>
#include <vector>

#include "server/reconstruction/reconstructor.h"
#include "server/surveillance/activity_timeline.h"
#include "server/surveillance/alert_rules.h"

namespace posewatch {

class SurveillanceMonitor {
 public:
  SurveillanceMonitor(const AlertRuleOptions& options, std::vector<std::string> labels,
                      double min_segment_seconds = 2.0);

  // A reconstructed pose: its action and root height feed the rules, its
  // action the timeline. Returns a segment when one has just closed.
  std::optional<ActivitySegment> PushPose(const PoseFrame& pose);
  // A sensor frame (WALL_US: when it was measured; 0 when unknown).
  void PushFrame(const SensorInput& input, int64_t wall_us, const SiteMask& battery_low,
                 std::vector<AlertEvent>* alerts);

  const ActivityTimeline& timeline() const { return timeline_; }
  ActivityTimeline& timeline() { return timeline_; }

 private:
  AlertRules rules_;
  std::vector<std::string> labels_;
  ActivityTimeline timeline_;
  RuleInput input_;
};

}  // namespace posewatch
