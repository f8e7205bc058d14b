#include "server/surveillance/fall_detector.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/constants.hpp>

namespace posewatch {
namespace {

double AngleDeg(const glm::dvec3& a, const glm::dvec3& b) {
  return std::acos(glm::clamp(glm::dot(a, b), -1.0, 1.0)) * 180.0 / glm::pi<double>();
}

}  // namespace

FallDetector::FallDetector(const FallDetectorOptions& o) : options_(o) {
  const auto frames = [&](double seconds) {
    return static_cast<int>(std::lround(seconds * o.rate));
  };
  peak_half_ = frames(0.5);
  after_begin_ = frames(1.5);
  after_end_ = frames(2.5);
  before_begin_ = frames(2.0);
  before_end_ = frames(1.0);
  history_ = frames(4.0);
  ring_.resize(static_cast<size_t>(history_ + after_end_ + 1));
}

glm::dvec3 FallDetector::MeanUp(long long a, long long b) const {
  a = std::max(a, Oldest());
  glm::dvec3 sum(0.0);
  for (long long i = a; i < b; ++i) sum += At(i).up;
  const double n = glm::length(sum);
  return n > 1e-12 ? sum / n : glm::dvec3(0, 1, 0);
}

bool FallDetector::IsPeak(long long t) const {
  const double v = At(t).force_g;
  if (v <= options_.candidate_g) return false;
  // Above everything in the half second before it, and not below anything after.
  for (long long j = std::max(t - peak_half_, Oldest()); j < t; ++j) {
    if (At(j).force_g >= v) return false;
  }
  for (long long j = t + 1; j <= t + peak_half_ && j < count_; ++j) {
    if (At(j).force_g > v) return false;
  }
  return true;
}

FallCandidate FallDetector::Decide(long long t, long long after_begin, long long after_end) const {
  const FallDetectorOptions& o = options_;
  FallCandidate c;
  c.impact_time = At(t).time;
  c.impact_g = At(t).force_g;
  const glm::dvec3 after = MeanUp(after_begin, after_end);
  // A stream that began less than a second before the impact: its first frame is "before".
  const long long oldest = std::max(t - history_, Oldest());
  const glm::dvec3 before =
      t - before_end_ > 0 ? MeanUp(t - before_begin_, t - before_end_) : At(oldest).up;
  c.tilt_after_deg = AngleDeg(after, glm::dvec3(0, 1, 0));
  c.change_deg = AngleDeg(before, after);
  c.max_change_deg = std::max(c.change_deg, AngleDeg(At(oldest).up, after));
  const long long step = std::max(1, peak_half_ / 2);
  for (long long s = oldest; s <= t - peak_half_; s += step) {
    c.max_change_deg = std::max(c.max_change_deg, AngleDeg(MeanUp(s, s + peak_half_), after));
  }
  double sum = 0, sum2 = 0, gyro = 0;
  const double n = static_cast<double>(after_end - after_begin);
  for (long long i = after_begin; i < after_end; ++i) {
    sum += At(i).force_g;
    sum2 += At(i).force_g * At(i).force_g;
    gyro += At(i).gyro;
  }
  const double mean = sum / n;
  c.after_sd_g = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
  c.after_gyro = gyro / n;
  const bool still = c.after_sd_g <= o.still_sd_g && c.after_gyro <= o.still_gyro;
  const bool lying = c.tilt_after_deg >= o.lying_tilt_deg && c.max_change_deg >= o.lying_change_deg;
  const bool strong = c.impact_g >= o.strong_g && c.change_deg >= o.strong_change_deg &&
                      c.tilt_after_deg >= o.strong_tilt_deg;
  c.fall = c.impact_g >= o.candidate_g && still && (lying || strong);
  return c;
}

std::optional<FallCandidate> FallDetector::Push(double time, const TrunkState& trunk) {
  if (!trunk.valid) return std::nullopt;
  ring_[static_cast<size_t>(count_) % ring_.size()] = {time, trunk.accel_g, trunk.up, trunk.gyro};
  const long long n = count_++;
  const long long t = n - after_end_;
  if (t < 0 || !IsPeak(t)) return std::nullopt;
  return Decide(t, t + after_begin_, t + after_end_);
}

void FallDetector::Finish(std::vector<FallCandidate>* out) const {
  // Impacts whose "after" began (1.5 s) and has at least half a second:
  // decided on that part of it. A later one is not known to have settled.
  const long long least = after_begin_ + peak_half_;
  for (long long t = std::max(Oldest(), count_ - after_end_); t <= count_ - least; ++t) {
    if (IsPeak(t)) out->push_back(Decide(t, t + after_begin_, count_));
  }
}

}  // namespace posewatch
