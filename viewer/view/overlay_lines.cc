#include "viewer/view/overlay_lines.h"

#include <cstdio>

#include "common/sensors/sensor_sites.h"
#include "viewer/view/alert_banner.h"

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
  // From the network: a time no take reaches (or NaN) is not converted.
  if (!(seconds >= 0 && seconds < 1e8)) return "?:??:??";
  char buf[32];
  const int s = static_cast<int>(seconds);
  std::snprintf(buf, sizeof(buf), "%d:%02d:%02d", s / 3600, s / 60 % 60, s % 60);
  return buf;
}

std::string LinkTrouble(const LinkSnapshot& snap, int64_t now_us) {
  if (snap.connected) return "";
  const std::string& p = snap.problem;
  if (p.empty()) return "connecting to the clinic server";
  // The TLS handshake's own failures (a certificate that does not verify).
  const bool identity = p.find("certificate") != std::string::npos ||
                        p.find("handshake") != std::string::npos ||
                        p.find("verify") != std::string::npos;
  std::string s = identity ? "the clinic server's identity cannot be checked"
                           : "the clinic server is not answering";
  if (snap.down_since_us > 0) s += " since " + LocalTimeOfDay(snap.down_since_us, now_us);
  return s + "; trying again";
}

void LiveOverlay(const LinkSnapshot& snap, const std::string& session, int64_t now_us, Lines* out) {
  out->Add("posewatch  session " + session, kWhite);
  if (!snap.connected) {
    out->Add(LinkTrouble(snap, now_us), kRed);
  } else {
    // A notice from the server while the link stays up (a request refused).
    if (!snap.problem.empty()) out->Add(snap.problem, kAmber);
    char buf[160];
    std::snprintf(buf, sizeof(buf), "link: %.0f poses/s, latency p50 %.1f ms p99 %.1f ms%s",
                  snap.pose_rate, snap.latency_p50_ms, snap.latency_p99_ms,
                  snap.status.capture_connected() ? "" : "; the capture laptop is not sending");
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
  // The totals and the past activities are in the strip (activity_strip.h).
  if (!st.posture().empty()) {
    out->Add("posture: " + st.posture() + " since " + Clock(st.posture_since()), kWhite);
  }
  if (st.has_current_activity() && !st.current_activity().label().empty()) {
    const wire::ActivitySegment& a = st.current_activity();
    out->Add("activity: " + a.label() + " since " + Clock(a.start()) +
                 (a.steps() ? " (" + std::to_string(a.steps()) + " steps)" : ""),
             kWhite);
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
