#pragma once
// A lean of the trunk forward and back within a few seconds: how one sits
// down on a chair and stands up from it. A belt remote tells sitting from
// standing by its tilt for some wearers only (SisFall: one sits at 7-16
// degrees, another stands at 25-33), so posture takes a lean followed by
// stillness as sitting down, and the next lean as standing up. Measured on
// SisFall: docs/surveillance.md.

#include <optional>
#include <vector>

namespace posewatch {

struct TrunkLeanOptions {
  double rate = 100;            // frames per second
  double min_lean_deg = 10;     // forward by this from the lowest tilt before ...
  double min_return_deg = 7;    // ... and back by this
  double max_half_s = 2.5;      // each way within this
  double rise_deg = 1;          // the lean began where the tilt rose this above the lowest
  double settle_s = 0.3;        // the lean has ended when over this the tilt has fallen ...
  double settle_deg = 1;        // ... less than this (a slow drift after it is no lean)
  double rising_again_deg = 2;  // or has risen this much from its lowest
};

struct TrunkLeanEvent {
  double start = 0, peak = 0, end = 0;  // seconds: where the rise began, the peak, the lowest after
  double lean_deg = 0;                  // the peak's tilt above the lowest before it
  bool from_walking = false;            // the trunk was walking when the lean began
};

class TrunkLean {
 public:
  explicit TrunkLean(const TrunkLeanOptions& options = {});

  // One frame: the trunk's tilt (degrees) and whether it walks. Returns a
  // lean once it has ended.
  std::optional<TrunkLeanEvent> Push(double time, double tilt_deg, bool walking);

 private:
  struct Frame {
    double time = 0, tilt = 0;
    bool walking = false;
  };
  const Frame& At(long long k) const { return ring_[static_cast<size_t>(k) % ring_.size()]; }
  // The lowest tilt of the last max_half_s, the start of a lean to come.
  long long LowestRecent() const;

  TrunkLeanOptions options_;
  int half_frames_ = 0, settle_frames_ = 0;
  std::vector<Frame> ring_;  // long enough for a whole lean
  long long frames_ = 0;
  // Frame numbers: the lowest tilt before a lean, where it began to rise,
  // the peak, the lowest since the peak.
  long long low_ = -1, rise_ = -1, peak_ = -1, after_ = -1;
  bool leaning_ = false;
};

}  // namespace posewatch
