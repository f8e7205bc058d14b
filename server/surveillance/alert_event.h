#pragma once
// What an alert rule reports: a kind, a severity, when, and the evidence
// (the signals and values that made it fire). The session gives it an id
// and a state (open, acknowledged, closed); posewatch-eval lists it.

#include <string>
#include <utility>
#include <vector>

namespace posewatch {

enum class AlertSeverity { kInfo = 0, kWarning = 1, kCritical = 2 };
std::string_view SeverityName(AlertSeverity s);

struct AlertEvent {
  std::string kind;  // fall, long_lying, inactivity, battery_low, remote_lost, ...
  AlertSeverity severity = AlertSeverity::kWarning;
  double time = 0;  // session seconds
  std::string message;
  std::vector<std::pair<std::string, double>> evidence;
};

}  // namespace posewatch
