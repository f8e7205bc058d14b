#pragma once
// The fall rule on the trunk remote (chest or belt), tuned on SisFall's real
// falls and daily activities (docs/surveillance.md). Every local peak of the
// specific force above candidate_g is a candidate impact; 2.5 s later it is
// decided on what came before and after it:
//   - after (1.5-2.5 s past the impact): the body still (little variation
//     of the force, little rotation), and
//   - either the trunk ends near lying, having turned a lot from any moment
//     of the 4 s before (a fall from walking, standing or sitting),
//   - or a strong impact, the trunk turned a lot from where it was 1-2 s
//     before, and it does not end upright (a fall that ends reclined).
// Lying down on a bed is slower and softer than the impact; a sit into a
// chair ends upright; a stumble or a jump leaves the trunk where it was.
// Causal: a candidate is decided 2.5 s after its impact. Frames at `rate`;
// it allocates nothing after construction.

#include <algorithm>
#include <optional>
#include <vector>

#include "server/surveillance/trunk_tracker.h"

namespace posewatch {

struct FallDetectorOptions {
  double rate = 100;               // frames per second
  double candidate_g = 1.9;        // an impact peak at least this
  double strong_g = 2.8;           // a strong impact
  double lying_tilt_deg = 65;      // ends near lying: tilt after at least this ...
  double lying_change_deg = 42.5;  // ... having turned at least this from any moment before
  double strong_change_deg = 48;   // strong impact: turned at least this from 1-2 s before ...
  double strong_tilt_deg = 30;     // ... and not upright after
  double still_sd_g = 0.20;        // after: the force varies at most this (standard deviation)
  double still_gyro = 1.0;         // after: mean angular speed at most this, rad/s
  double refractory_seconds = 10;  // after an alert, candidates are ignored this long
};

// A candidate impact, decided.
struct FallCandidate {
  double impact_time = 0, impact_g = 0;
  double tilt_after_deg = 0;  // the trunk's tilt 1.5-2.5 s after
  double change_deg = 0;      // its turn from 1-2 s before
  double max_change_deg = 0;  // its largest turn from any half second of the 4 s before
  double after_sd_g = 0, after_gyro = 0;
  bool fall = false;
};

class FallDetector {
 public:
  explicit FallDetector(const FallDetectorOptions& options = {});

  // One frame of the trunk. Returns the candidate whose impact was 2.5 s ago, if any.
  std::optional<FallCandidate> Push(double time, const TrunkState& trunk);
  // The stream has ended: the candidates still waiting, decided on what came after them.
  void Finish(std::vector<FallCandidate>* out) const;

 private:
  struct Sample {
    double time = 0;
    double force_g = 0;
    glm::dvec3 up{0, 1, 0};
    double gyro = 0;
  };
  const Sample& At(long long i) const { return ring_[static_cast<size_t>(i) % ring_.size()]; }
  // The first frame still held.
  long long Oldest() const { return std::max(0LL, count_ - static_cast<long long>(ring_.size())); }
  // The mean trunk direction over frames [A, B), clamped to the oldest held.
  glm::dvec3 MeanUp(long long a, long long b) const;
  bool IsPeak(long long t) const;
  // Candidate T on its "after" frames [AFTER_BEGIN, AFTER_END).
  FallCandidate Decide(long long t, long long after_begin, long long after_end) const;

  FallDetectorOptions options_;
  int peak_half_, after_begin_, after_end_, before_begin_, before_end_, history_;
  std::vector<Sample> ring_;  // the frames a decision looks at: the 4 s before to 2.5 s after
  long long count_ = 0;
};

}  // namespace posewatch
