#pragma once
// Posture from the trunk remote alone: upright, sitting (or reclined),
// lying, and the transitions between them with their times (sit down, stand
// up, lie down, get up). Sitting and lying are taken only while the body is
// still (jogging swings the tracked tilt far), once they have held for a
// while; a posture began when its run first appeared, so a bend or a
// stumble is no transition. Sitting is also told by the lean of sitting
// down (TrunkLean), whatever the tilt, and then began at the lean's peak,
// as standing up began at the next lean's. Thresholds measured on SisFall:
// docs/surveillance.md.

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/surveillance/trunk_lean.h"
#include "server/surveillance/trunk_tracker.h"

namespace posewatch {

enum class Posture { kUnknown, kUpright, kSitting, kLying };
std::string_view PostureName(Posture p);  // "unknown", "upright", "sitting", "lying"

struct PostureSegment {
  Posture posture = Posture::kUnknown;
  double start = 0, end = 0;  // seconds
};

struct PostureTransition {
  std::string kind;  // sit_down, stand_up, lie_down, get_up
  double time = 0;   // when the new posture began
};
// The transition from A to B ("" when there is none to name, e.g. unknown to upright).
std::string TransitionName(Posture from, Posture to);

struct PostureOptions {
  double rate = 100;            // frames per second
  double lying_deg = 60;        // tilt at or above this, still: lying ...
  double leave_lying_deg = 45;  // ... until the tilt is below this
  double sitting_deg = 30;      // from this to lying, still: sitting or reclined
  double upright_deg = 20;      // below this: upright
  double walking_sd_g = 0.10;  // or below leave_lying_deg, moving like this (the force's deviation)
  double lying_hold_s = 1.0, sitting_hold_s = 2.0, upright_hold_s = 1.0;
  double still_sd_g = 0.10;       // still: over the last second the force varies less than this ...
  double still_gyro = 0.6;        // ... and the mean angular speed is below this, rad/s
  TrunkLeanOptions lean;          // a lean forward and back (its rate is this one's) ...
  double seat_settle_s = 2.0;     // ... then still within this, not walking before: sat down
  double seat_max_lean_deg = 60;  // a deeper lean is a bend (chairs: 10-51 degrees)
  double seat_hold_s = 1.0;       // sitting after a lean holds this long, not sitting_hold_s
  double seated_walking_s = 2.0;  // and ends after walking this long, or the next lean
};

class TrunkPosture {
 public:
  explicit TrunkPosture(const PostureOptions& options = {});

  // One frame's trunk. Returns the transition when a posture has just been taken.
  std::optional<PostureTransition> Push(double time, const TrunkState& trunk);
  // Closes the open segment (end of the stream).
  void Finish();

  Posture current() const { return current_ ? current_->posture : Posture::kUnknown; }
  const std::optional<PostureSegment>& open_segment() const { return current_; }
  const std::vector<PostureSegment>& segments() const { return closed_; }
  const PostureOptions& options() const { return options_; }
  // How much the trunk's force varied over the last second (standard deviation, g).
  double force_sd_g() const { return force_sd_g_; }
  // Seconds per posture (indexed by Posture), the open segment included.
  std::array<double, 4> Seconds() const;

 private:
  // A run of frames meeting a posture's condition: how long, since when.
  struct Run {
    int frames = 0;
    double since = 0;
    void Step(bool holds, double time) {
      if (!holds)
        frames = 0;
      else if (frames++ == 0)
        since = time;
    }
  };
  std::optional<PostureTransition> Take(Posture p, double since, double time);
  void Close();

  PostureOptions options_;
  std::vector<std::pair<double, double>> ring_;  // the last second: force (g), angular speed
  double force_sum_ = 0, force2_sum_ = 0, gyro_sum_ = 0, force_sd_g_ = 0;
  long long frames_ = 0;
  Run lying_, sitting_, upright_, walking_;
  TrunkLean lean_;
  // A lean just ended, not yet followed by stillness: its peak.
  std::optional<double> sit_cue_;
  double cue_end_ = 0;  // when that lean ended
  // Seated since a lean (its peak): sitting at whatever tilt, until the
  // trunk leans again, walks, or lies down.
  std::optional<double> seated_;
  std::optional<double> stood_;  // the peak of the lean that stood up, until upright is taken
  double last_seated_ = -1e9;    // when last seated or sitting
  std::optional<PostureSegment> current_;
  double last_time_ = 0;
  std::vector<PostureSegment> closed_;
  std::array<double, 4> closed_seconds_{};  // per Posture
};

}  // namespace posewatch
