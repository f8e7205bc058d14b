#pragma once
// One replay control for both kinds of replay, a local BVH and a recording
// on the server: keys to time, speed and pause, the clock that moves it on,
// and the line that shows it.

#include <optional>
#include <string>
#include <string_view>

namespace posewatch {

struct ReplayState {
  double time = 0, duration = 0;  // seconds
  double speed = 1;               // 1/16 to 16
  bool paused = false;
};

enum class ReplayKey { kPause, kBack, kForward, kFaster, kSlower };

inline constexpr double kReplaySeekSeconds = 5;
inline constexpr std::string_view kReplayKeys =
    "space: pause  left/right: seek 5 s  up/down: speed";

// Space pauses or goes on (from the start again once at the end),
// left/right seek 5 s within the replay, up/down double or halve the speed.
ReplayState Apply(ReplayState state, ReplayKey key);

// STATE after DT seconds of replay time (wall time times the speed, or one
// frame's worth for a headless run); it stops, paused, at the end. True when
// the end was reached now.
bool Advance(ReplayState* state, double dt);

// "replay WHAT  0:00:05 / 0:01:00  speed 2x  [paused]"
std::string ReplayLine(std::string_view what, const ReplayState& state);

}  // namespace posewatch
