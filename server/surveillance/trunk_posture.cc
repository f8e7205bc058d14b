#include "server/surveillance/trunk_posture.h"

#include <algorithm>
#include <cmath>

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
    : options_(options),
      ring_(static_cast<size_t>(std::max(1.0, std::round(options.rate)))),
      lean_([&] {
        TrunkLeanOptions lean = options.lean;
        lean.rate = options.rate;
        return lean;
      }()) {}

std::optional<PostureTransition> TrunkPosture::Take(Posture p, double since, double time) {
  Posture from = current();
  if (current_ && since <= current_->start) {
    // P held already when the open posture was taken: that one never lasted.
    current_.reset();
    from = closed_.empty() ? Posture::kUnknown : closed_.back().posture;
    if (!closed_.empty()) since = std::max(since, closed_.back().end);
    if (from == p) {
      current_ = closed_.back();
      closed_seconds_[static_cast<int>(p)] -= current_->end - current_->start;
      closed_.pop_back();
      current_->end = time;
      return std::nullopt;
    }
  }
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
  // A lean is sitting down, or standing up when it began seated; a bend is
  // neither. Standing up quickly can read as walking before the lean ends.
  const std::optional<TrunkLeanEvent> lean = lean_.Push(time, tilt, walking);
  if (lean && lean->lean_deg < o.seat_max_lean_deg) {
    if (seated_ || lean->start <= last_seated_) {
      seated_.reset();
    } else if (current() != Posture::kLying && !lean->from_walking) {
      sit_cue_ = lean->peak;
      cue_end_ = lean->end;
    }
  }
  if (sit_cue_ && still && time - cue_end_ <= o.seat_settle_s) {
    seated_ = sit_cue_;
    sit_cue_.reset();
  } else if (sit_cue_ && time - cue_end_ > o.seat_settle_s) {
    sit_cue_.reset();
  }
  if (walking) seated_.reset();
  if (seated_ || current() == Posture::kSitting) last_seated_ = time;
  lying_.Step(tilt >= o.lying_deg && still, time);
  sitting_.Step((tilt >= o.sitting_deg || seated_) && tilt < o.lying_deg && still, time);
  // Walking is upright, however the remote sits on the belt.
  upright_.Step((tilt < o.upright_deg && !seated_) || (tilt < o.leave_lying_deg && walking), time);
  const auto held = [&](const Run& r, double seconds) { return r.frames >= seconds * o.rate; };
  const Posture now = current();
  // Sat down at the lean's peak, when a lean told it.
  const auto sat_since = [&] {
    return seated_ ? std::min(*seated_, sitting_.since) : sitting_.since;
  };
  if (now != Posture::kLying && held(lying_, o.lying_hold_s)) {
    seated_.reset();
    return Take(Posture::kLying, lying_.since, time);
  }
  if (now == Posture::kLying) {
    if (tilt >= o.leave_lying_deg) return std::nullopt;
    if (held(upright_, o.upright_hold_s)) return Take(Posture::kUpright, upright_.since, time);
    if (held(sitting_, seated_ ? o.seat_hold_s : o.sitting_hold_s))
      return Take(Posture::kSitting, sat_since(), time);
    return std::nullopt;
  }
  if (now != Posture::kSitting && held(sitting_, seated_ ? o.seat_hold_s : o.sitting_hold_s)) {
    return Take(Posture::kSitting, sat_since(), time);
  }
  if (now != Posture::kUpright && held(upright_, o.upright_hold_s)) {
    return Take(Posture::kUpright, upright_.since, time);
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
