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
    : options_(options), ring_(static_cast<size_t>(std::max(1.0, std::round(options.rate)))) {}

std::optional<PostureTransition> TrunkPosture::Take(Posture p, double since, double time) {
  const Posture from = current();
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
  lying_.Step(tilt >= o.lying_deg && still, time);
  sitting_.Step(tilt >= o.sitting_deg && tilt < o.lying_deg && still, time);
  // Walking is upright, however the remote sits on the belt.
  upright_.Step(tilt < o.upright_deg || (tilt < o.leave_lying_deg && force_sd_g_ >= o.walking_sd_g),
                time);
  const auto held = [&](const Run& r, double seconds) { return r.frames >= seconds * o.rate; };
  const Posture now = current();
  if (now != Posture::kLying && held(lying_, o.lying_hold_s)) {
    return Take(Posture::kLying, lying_.since, time);
  }
  if (now == Posture::kLying) {
    if (tilt >= o.leave_lying_deg) return std::nullopt;
    if (held(upright_, o.upright_hold_s)) return Take(Posture::kUpright, upright_.since, time);
    if (held(sitting_, o.sitting_hold_s)) return Take(Posture::kSitting, sitting_.since, time);
    return std::nullopt;
  }
  if (now != Posture::kSitting && held(sitting_, o.sitting_hold_s)) {
    return Take(Posture::kSitting, sitting_.since, time);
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
