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

std::string LocalTimeOfDay(int64_t unix_us, int64_t now_us) {
  const std::time_t t = static_cast<std::time_t>(unix_us / 1000000);
  const std::time_t now = static_cast<std::time_t>(now_us / 1000000);
  std::tm tm{}, today{};
  if (localtime_r(&t, &tm) == nullptr || localtime_r(&now, &today) == nullptr) return "?";
  const bool same_day = tm.tm_year == today.tm_year && tm.tm_yday == today.tm_yday;
  char buf[32];
  std::strftime(buf, sizeof(buf), same_day ? "%H:%M" : "%d %b %H:%M", &tm);
  return buf;
}

const wire::Alert* BannerAlert(const std::deque<wire::Alert>& alerts) {
  const wire::Alert* shown = nullptr;
  for (auto it = alerts.rbegin(); it != alerts.rend(); ++it) {
    if (it->state() != wire::ALERT_OPEN) continue;
    if (it->severity() == wire::SEVERITY_CRITICAL) return &*it;
    if (shown == nullptr) shown = &*it;
  }
  return shown;
}

std::optional<uint64_t> AlertKeyTarget(const std::deque<wire::Alert>& alerts, bool close) {
  if (const wire::Alert* shown = BannerAlert(alerts)) return shown->id();
  if (!close) return std::nullopt;
  for (auto it = alerts.rbegin(); it != alerts.rend(); ++it) {
    if (it->state() == wire::ALERT_ACKNOWLEDGED) return it->id();
  }
  return std::nullopt;
}

std::optional<Banner> AlertBanner(const std::deque<wire::Alert>& alerts, bool may_acknowledge,
                                  int64_t now_us) {
  const wire::Alert* shown = BannerAlert(alerts);
  if (shown == nullptr) return std::nullopt;
  Banner b;
  b.critical = shown->severity() == wire::SEVERITY_CRITICAL;
  b.headline = AlertInWords(shown->kind());
  if (shown->raised_time_us() > 0) {
    b.headline += " at " + LocalTimeOfDay(shown->raised_time_us(), now_us);
  }
  b.detail = shown->message();
  b.action = may_acknowledge ? "Press A to acknowledge (C closes it)"
                             : "The clinic has been alerted; its staff acknowledge it";
  return b;
}

}  // namespace posewatch
