#pragma once
// The alert a family member must see first, in words: the newest open
// critical alert, else the newest open one; what happened, when, and how to
// acknowledge it.

#include <cstdint>
#include <deque>
#include <optional>
#include <string>

#include "proto/posewatch.pb.h"

namespace posewatch {

struct Banner {
  std::string headline;  // "A fall at 14:02"
  std::string detail;    // the server's message
  std::string action;    // "Press A to acknowledge (C closes it)"
  bool critical = false;
};

// What an alert kind means, for people ("capture_offline": "The capture
// laptop went offline"); an unknown kind is shown with spaces.
std::string AlertInWords(const std::string& kind);

// HH:MM in local time of a wall-clock time in microseconds since the epoch.
std::string LocalTimeOfDay(int64_t unix_us);

// None when no alert is open.
std::optional<Banner> AlertBanner(const std::deque<wire::Alert>& alerts);

}  // namespace posewatch
