#include "server/surveillance/surveillance_monitor.h"

namespace posewatch {

SurveillanceMonitor::SurveillanceMonitor(const AlertRuleOptions& options,
                                         std::vector<std::string> labels,
                                         double min_segment_seconds)
    : rules_(options), labels_(std::move(labels)), timeline_(min_segment_seconds) {}

std::optional<ActivitySegment> SurveillanceMonitor::PushPose(const PoseFrame& pose) {
  const std::string& label = pose.label >= 0 && static_cast<size_t>(pose.label) < labels_.size()
                                 ? labels_[pose.label]
                                 : "";
  input_.label = label;
  input_.root_height = pose.root_position.y;
  return timeline_.Push(pose.time, label, pose.confidence);
}

void SurveillanceMonitor::PushFrame(const SensorInput& in, int64_t wall_us,
                                    const SiteMask& battery_low, std::vector<AlertEvent>* alerts) {
  input_.time = in.time;
  input_.wall_time_us = wall_us;
  input_.readings = &in.readings;
  input_.present = in.present;
  input_.battery_low = battery_low;
  rules_.Push(input_, alerts);
  for (int ankle : {0, 1}) {
    const int site = static_cast<int>(ankle ? SensorSite::kRightAnkle : SensorSite::kLeftAnkle);
    if (in.present[site]) timeline_.PushAnkle(ankle, in.time, glm::length(in.readings[site].accel));
  }
}

}  // namespace posewatch
