#include "viewer/view/overlay_lines.h"

#include <cstdio>

#include "common/sensors/sensor_sites.h"

namespace posewatch {

std::string SiteNames(uint32_t mask) {
  std::string s;
  for (int i = 0; i < kSensorSiteCount; ++i) {
    if (!(mask >> i & 1)) continue;
    if (!s.empty()) s += ", ";
    s += SiteName(static_cast<SensorSite>(i));
  }
  return s;
}

std::string Clock(double seconds) {
  char buf[32];
  const int s = static_cast<int>(seconds);
  std::snprintf(buf, sizeof(buf), "%d:%02d:%02d", s / 3600, s / 60 % 60, s % 60);
  return buf;
}

void LiveOverlay(const LinkSnapshot& snap, const std::string& session, Lines* out) {
  out->Add("posewatch  session " + session, kWhite);
  if (!snap.connected) {
    out->Add("link down: " + (snap.problem.empty() ? std::string("connecting") : snap.problem),
             kRed);
  } else {
    char buf[160];
    std::snprintf(buf, sizeof(buf), "link: %.0f poses/s, latency p50 %.1f ms p99 %.1f ms%s",
                  snap.pose_rate, snap.latency_p50_ms, snap.latency_p99_ms,
                  snap.status.capture_connected() ? "" : ", capture node offline");
    out->Add(buf, snap.status.capture_connected() ? kGrey : kAmber);
  }
  if (snap.pose && snap.skeleton) {
    const auto& labels = snap.skeleton->action_labels;
    const uint32_t a = snap.pose->action();
    char buf[160];
    std::snprintf(buf, sizeof(buf), "action now: %s (%.0f%%)",
                  a < labels.size() ? labels[a].c_str() : "?", 100.0 * snap.pose->confidence());
    out->Add(buf, kWhite);
    if (snap.pose->trunk_only()) {
      out->Add("trunk remote only: the figure shows the trunk's tilt and posture", kGrey);
    }
  }
  const wire::SessionStatus& st = snap.status;
  if (!st.posture().empty()) {
    std::string line = "posture: " + st.posture() + " since " + Clock(st.posture_since()) + " (";
    bool first = true;
    for (const char* p : {"upright", "sitting", "lying"}) {
      const auto it = st.posture_seconds().find(p);
      if (it == st.posture_seconds().end()) continue;
      line += (first ? "" : ", ") + std::string(p) + " " + Clock(it->second);
      first = false;
    }
    out->Add(line + ")", kWhite);
  }
  if (st.has_current_activity() && !st.current_activity().label().empty()) {
    out->Add("activity: " + st.current_activity().label() + " since " +
                 Clock(st.current_activity().start()),
             kWhite);
  }
  for (int i = st.recent_activities_size() - 1; i >= 0; --i) {
    const wire::ActivitySegment& s = st.recent_activities(i);
    out->Add("  " + s.label() + " " + Clock(s.start()) + "-" + Clock(s.end()) +
                 (s.steps() ? " (" + std::to_string(s.steps()) + " steps)" : ""),
             kGrey);
  }
  if (uint32_t missing = st.missing_sites())
    out->Add("missing remotes: " + SiteNames(missing), kAmber);
  if (st.take_ended()) out->Add("take ended", kGrey);
  int shown = 0;
  for (auto it = snap.alerts.rbegin(); it != snap.alerts.rend() && shown < 4; ++it) {
    if (it->state() == wire::ALERT_CLOSED) continue;
    ++shown;
    const bool open = it->state() == wire::ALERT_OPEN;
    out->Add(
        "alert #" + std::to_string(it->id()) + " " + it->kind() + ": " + it->message() +
            (open ? "  [A: acknowledge]" : "  (acknowledged by " + it->acknowledged_by() + ")"),
        it->severity() == wire::SEVERITY_CRITICAL && open ? kRed : kAmber);
  }
}

}  // namespace posewatch
