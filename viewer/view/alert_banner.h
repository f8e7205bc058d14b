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
  std::string action;    // "Press A to acknowledge (C closes it)", or for family: who will
  bool critical = false;
};

// What an alert kind means, for people ("capture_offline": "The capture
// laptop went offline"); an unknown kind is shown with spaces.
std::string AlertInWords(const std::string& kind);

// HH:MM in local time of a wall-clock time in microseconds since the epoch,
// with the date ("17 Dec 14:02") when it is not on NOW_US's day.
std::string LocalTimeOfDay(int64_t unix_us, int64_t now_us);

// The alert the banner shows, and A and C act on: the newest open critical
// one, else the newest open one; null when none is open.
const wire::Alert* BannerAlert(const std::deque<wire::Alert>& alerts);

// What A (or with CLOSE, C) acts on: the banner's alert; with none open, C
// closes the newest acknowledged one.
std::optional<uint64_t> AlertKeyTarget(const std::deque<wire::Alert>& alerts, bool close);

// None when no alert is open. MAY_ACKNOWLEDGE: this viewer's credential is
// the clinic's (a family viewer is told the clinic has it).
std::optional<Banner> AlertBanner(const std::deque<wire::Alert>& alerts, bool may_acknowledge,
                                  int64_t now_us);

}  // namespace posewatch
