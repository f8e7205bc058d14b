#include "viewer/view/replay_control.h"

#include <algorithm>
#include <cstdio>

#include "viewer/view/overlay_lines.h"

namespace posewatch {

ReplayState Apply(ReplayState s, ReplayKey key) {
  switch (key) {
    case ReplayKey::kPause:
      s.paused = !s.paused;
      if (!s.paused && s.time >= s.duration) s.time = 0;
      break;
    case ReplayKey::kBack:
      s.time = std::max(0.0, s.time - kReplaySeekSeconds);
      break;
    case ReplayKey::kForward:
      s.time = std::min(s.duration, s.time + kReplaySeekSeconds);
      break;
    case ReplayKey::kFaster:
      s.speed = std::min(16.0, s.speed * 2);
      break;
    case ReplayKey::kSlower:
      s.speed = std::max(1.0 / 16, s.speed / 2);
      break;
  }
  return s;
}

bool Advance(ReplayState* s, double dt) {
  if (s->paused) return false;
  s->time += dt;
  if (s->time < s->duration) return false;
  s->time = s->duration;
  s->paused = true;
  return true;
}

std::string ReplayLine(std::string_view what, const ReplayState& s) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "  speed %gx", s.speed);
  return "replay " + std::string(what) + "  " + Clock(s.time) + " / " + Clock(s.duration) + buf +
         (s.paused ? "  [paused]" : "");
}

}  // namespace posewatch
