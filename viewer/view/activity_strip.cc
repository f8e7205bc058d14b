#include "viewer/view/activity_strip.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "viewer/view/overlay_lines.h"

namespace posewatch {

glm::vec3 ActivityColour(const std::string& label) {
  static const std::pair<const char*, glm::vec3> kColours[] = {
      {"walk", {0.30f, 0.75f, 0.35f}},  {"run", {0.10f, 0.55f, 0.20f}},
      {"sit", {0.30f, 0.55f, 0.90f}},   {"lie", {0.75f, 0.45f, 0.85f}},
      {"lift", {0.95f, 0.65f, 0.20f}},  {"climb", {0.85f, 0.80f, 0.30f}},
      {"jump", {0.90f, 0.50f, 0.45f}},  {"reach", {0.40f, 0.80f, 0.80f}},
      {"wave", {0.55f, 0.75f, 0.60f}},  {"bow", {0.65f, 0.60f, 0.50f}},
      {"dance", {0.95f, 0.55f, 0.75f}}, {"box", {0.80f, 0.35f, 0.35f}},
  };
  for (const auto& [name, colour] : kColours) {
    if (label == name) return colour;
  }
  return glm::vec3(0.55f);  // still, other
}

ActivityStrip MakeActivityStrip(const wire::SessionStatus& st) {
  ActivityStrip strip;
  std::map<std::string, double> seconds;
  const auto add = [&](const wire::ActivitySegment& s) {
    if (s.label().empty() || !std::isfinite(s.start()) || !std::isfinite(s.end()) ||
        s.end() < s.start()) {
      return;
    }
    strip.spans.push_back({s.start(), s.end(), s.label(), ActivityColour(s.label())});
    seconds[s.label()] += s.end() - s.start();
  };
  for (const wire::ActivitySegment& s : st.recent_activities()) add(s);
  if (st.has_current_activity()) add(st.current_activity());
  if (!strip.spans.empty()) strip.begin = strip.spans.front().start;
  for (const StripSpan& s : strip.spans) {
    strip.begin = std::min(strip.begin, s.start);
    strip.end = std::max(strip.end, s.end);
  }
  // The day's totals when the server sends them (between takes too), else
  // the recent ones' and the take's.
  std::map<std::string, double> activities, postures_today;
  for (const auto& [label, sec] : st.today_activity_seconds()) {
    if (std::isfinite(sec) && sec > 0) activities[label] = sec;
  }
  for (const auto& [name, sec] : st.today_posture_seconds()) {
    if (std::isfinite(sec) && sec > 0) postures_today[name] = sec;
  }
  const bool today = !activities.empty() || !postures_today.empty();
  if (!today && strip.spans.empty()) return strip;
  std::string activity_text;
  for (const auto& [label, sec] : today ? activities : seconds) {
    activity_text += "  " + label + " " + Clock(sec);
  }
  std::string postures;
  for (const char* p : {"upright", "sitting", "lying"}) {
    double sec = 0;
    if (today) {
      const auto it = postures_today.find(p);
      if (it != postures_today.end()) sec = it->second;
    } else if (const auto it = st.posture_seconds().find(p); it != st.posture_seconds().end()) {
      sec = it->second;
    }
    if (!std::isfinite(sec) || sec <= 0) continue;
    postures += (postures.empty() ? "" : ", ") + std::string(p) + " " + Clock(sec);
  }
  strip.legend = (today ? "today:" : "recent:") + activity_text;
  if (!postures.empty()) {
    strip.legend +=
        (activity_text.empty() ? "  " : "; ") + std::string(today ? "" : "take: ") + postures;
  }
  return strip;
}

}  // namespace posewatch
