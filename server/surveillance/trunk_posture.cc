#include "server/surveillance/trunk_posture.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace posewatch {

std::string_view PostureName(Posture p) {
  switch (p) {
    case Posture::kUnknown:
      return "unknown";
    case Posture::kUpright:
      return "upright";
    case Posture::kSitting:
      return "sitting";
    case Posture::kLying:
      return "lying";
  }
  return "?";
}

std::string TransitionName(Posture from, Posture to) {
  using P = Posture;
  if (from == P::kUnknown || from == to) return "";
  if (to == P::kLying) return "lie_down";
  if (from == P::kLying) return "get_up";
  if (to == P::kSitting) return "sit_down";
  return "stand_up";
}

TrunkPosture::TrunkPosture(const PostureOptions& options)
    : options_([&] {
        PostureOptions o = options;
        o.lean.rate = o.rate;
        return o;
      }()),
      ring_(static_cast<size_t>(std::max(1.0, std::round(options.rate)))),
      lean_(options_.lean) {}

std::optional<PostureTransition> TrunkPosture::Take(Posture p, double since, double time) {
  Posture from = current();
  if (current_ && since <= current_->start && closed_.empty()) {
    // The first posture, taken by the tilt before a lean told a sitting from
    // its peak, earlier: it never lasted, and is dropped. (Later ones cannot
    // be: a lean begun before them began seated, or lying.)
    from = Posture::kUnknown;
    current_.reset();
  }
  stood_.reset();
  if (current_) {
    since = std::max(since, current_->start);
    current_->end = since;
    Close();
  }
  current_ = PostureSegment{p, since, time};
  const std::string kind = TransitionName(from, p);
  if (kind.empty()) return std::nullopt;
  return PostureTransition{kind, since};
}

std::optional<PostureTransition> TrunkPosture::Push(double time, const TrunkState& trunk) {
  if (!trunk.valid) return std::nullopt;
  last_time_ = time;
  if (current_) current_->end = time;
  // Stillness over the last second.
  auto& slot = ring_[static_cast<size_t>(frames_++) % ring_.size()];
  force_sum_ += trunk.accel_g - slot.first;
  force2_sum_ += trunk.accel_g * trunk.accel_g - slot.first * slot.first;
  gyro_sum_ += trunk.gyro - slot.second;
  slot = {trunk.accel_g, trunk.gyro};
  const double n = static_cast<double>(std::min(static_cast<size_t>(frames_), ring_.size()));
  const double mean = force_sum_ / n;
  force_sd_g_ = std::sqrt(std::max(0.0, force2_sum_ / n - mean * mean));
  const bool still = force_sd_g_ < options_.still_sd_g && gyro_sum_ / n < options_.still_gyro;

  const PostureOptions& o = options_;
  const double tilt = trunk.tilt_deg;
  const bool walking = force_sd_g_ >= o.walking_sd_g;
  // A lean is sitting down, or standing up when it began seated (or just
  // after sitting down, before the trunk was still); a bend is neither.
  // Standing up quickly can read as walking before the lean ends.
  const std::optional<TrunkLeanEvent> lean = lean_.Push(time, tilt, walking);
  if (sit_cue_ && time - cue_end_ > o.seat_settle_s) sit_cue_.reset();  // never still
  if (lean && lean->lean_deg < o.seat_max_lean_deg) {
    if (seated_ || sit_cue_ || lean->start <= last_seated_) {
      seated_.reset();
      sit_cue_.reset();
      stood_ = lean->peak;
    } else if (current() != Posture::kLying && !lean->from_walking) {
      sit_cue_ = lean->peak;
      cue_end_ = lean->end;
    }
  }
  if (sit_cue_ && still) {
    seated_ = std::exchange(sit_cue_, std::nullopt);
    stood_.reset();
  }
  // Seated, walking must last: a jolt in the chair swings the force over
  // the whole second it is measured on.
  walking_.Step(walking, time);
  if (seated_ && walking_.frames >= o.seated_walking_s * o.rate) {
    seated_.reset();
    stood_ = walking_.since;
  }
  if (seated_ || current() == Posture::kSitting) last_seated_ = time;
  lying_.Step(tilt >= o.lying_deg && still, time);
  sitting_.Step((tilt >= o.sitting_deg || seated_) && tilt < o.lying_deg && still, time);
  // Walking is upright, however the remote sits on the belt.
  upright_.Step(!seated_ && (tilt < o.upright_deg || (tilt < o.leave_lying_deg && walking)), time);
  const auto held = [&](const Run& r, double seconds) { return r.frames >= seconds * o.rate; };
  const double sitting_hold = seated_ ? o.seat_hold_s : o.sitting_hold_s;
  const Posture now = current();
  // Sat down or stood up at the lean's peak, when a lean told it.
  const auto sat_since = [&] {
    return seated_ ? std::min(*seated_, sitting_.since) : sitting_.since;
  };
  // A stand-up told that long before upright's run began was no stand-up
  // (a reach while seated by the tilt): a lean's return, or seated_walking_s.
  const auto stood_since = [&] {
    const bool told = stood_ && current_ && *stood_ > current_->start &&
                      upright_.since - *stood_ <= o.lean.max_half_s + o.seated_walking_s;
    return told ? std::min(*stood_, upright_.since) : upright_.since;
  };
  if (now != Posture::kLying && held(lying_, o.lying_hold_s)) {
    seated_.reset();
    return Take(Posture::kLying, lying_.since, time);
  }
  if (now == Posture::kLying) {
    if (tilt >= o.leave_lying_deg) return std::nullopt;
    if (held(upright_, o.upright_hold_s)) return Take(Posture::kUpright, stood_since(), time);
    if (held(sitting_, sitting_hold)) return Take(Posture::kSitting, sat_since(), time);
    return std::nullopt;
  }
  if (now != Posture::kSitting && held(sitting_, sitting_hold)) {
    return Take(Posture::kSitting, sat_since(), time);
  }
  if (now != Posture::kUpright && held(upright_, o.upright_hold_s)) {
    return Take(Posture::kUpright, stood_since(), time);
  }
  return std::nullopt;
}

void TrunkPosture::Finish() {
  if (!current_) return;
  current_->end = last_time_;
  Close();
  current_.reset();
}

std::array<double, 4> TrunkPosture::Seconds() const {
  std::array<double, 4> total = closed_seconds_;
  if (current_) total[static_cast<int>(current_->posture)] += current_->end - current_->start;
  return total;
}

void TrunkPosture::Close() {
  closed_.push_back(*current_);
  closed_seconds_[static_cast<int>(current_->posture)] += current_->end - current_->start;
}

}  // namespace posewatch
