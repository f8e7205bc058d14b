#include "viewer/view/alert_banner.h"

#include <ctime>
#include <utility>

namespace posewatch {

std::string AlertInWords(const std::string& kind) {
  static const std::pair<const char*, const char*> kWords[] = {
      {"fall", "A fall"},
      {"long_lying", "Lying down for a long time"},
      {"inactivity", "No movement for a long time"},
      {"battery_low", "A remote's battery is low"},
      {"remote_lost", "A remote stopped sending"},
      {"remote_back", "A remote is back"},
      {"capture_offline", "The capture laptop went offline"},
      {"capture_online", "The capture laptop is back"},
      {"capture_conflict", "Someone else is sending as this capture laptop"},
      {"recording_failed", "The recording stopped"},
      {"recording_damaged", "Part of the recording is damaged"},
      {"recording_resumed", "The recording goes on"},
      {"reconstruction_behind", "The figure is running late"},
  };
  for (const auto& [k, words] : kWords) {
    if (kind == k) return words;
  }
  std::string out = kind;
  for (char& c : out) c = c == '_' ? ' ' : c;
  return out;
}

std::string LocalTimeOfDay(int64_t unix_us) {
  const std::time_t t = static_cast<std::time_t>(unix_us / 1000000);
  std::tm tm{};
  if (localtime_r(&t, &tm) == nullptr) return "?";
  char buf[16];
  std::strftime(buf, sizeof(buf), "%H:%M", &tm);
  return buf;
}

std::optional<Banner> AlertBanner(const std::deque<wire::Alert>& alerts) {
  const wire::Alert* shown = nullptr;
  for (auto it = alerts.rbegin(); it != alerts.rend(); ++it) {
    if (it->state() != wire::ALERT_OPEN) continue;
    const bool critical = it->severity() == wire::SEVERITY_CRITICAL;
    if (shown == nullptr || (critical && shown->severity() != wire::SEVERITY_CRITICAL))
      shown = &*it;
    if (critical) break;
  }
  if (shown == nullptr) return std::nullopt;
  Banner b;
  b.critical = shown->severity() == wire::SEVERITY_CRITICAL;
  b.headline = AlertInWords(shown->kind());
  if (shown->raised_time_us() > 0) b.headline += " at " + LocalTimeOfDay(shown->raised_time_us());
  b.detail = shown->message();
  b.action = "Press A to acknowledge (C closes it)";
  return b;
}

}  // namespace posewatch
