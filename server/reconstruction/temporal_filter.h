#pragma once
// The 7-tap Gaussian filter of eq. (15) over poses. Centred, so each output
// frame waits for the three after it: LatencyFrames() frames (100 ms at the
// 30 Hz database rate). At the start the first pose stands in for the missing
// past; Flush() repeats the last pose for the missing future.

#include <array>
#include <span>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "common/motion/pose_frame.h"

namespace posewatch {

// The thesis' taps sum to 1.001; they are applied normalised to 1 so a
// standing pose stays where it is.
inline constexpr std::array<double, 7> kThesisTaps = {0.006, 0.061, 0.242, 0.383,
                                                      0.242, 0.061, 0.006};
std::array<double, 7> NormalisedTaps();

class TemporalFilter {
 public:
  // ENABLED false: a pass-through with no latency.
  TemporalFilter(int joints, bool enabled);

  static constexpr int LatencyFrames() { return 3; }
  int latency() const { return enabled_ ? LatencyFrames() : 0; }

  // Returns true and fills OUT when a filtered pose is ready.
  bool Push(const PoseFrame& in, PoseFrame* out);
  // After the last Push: the remaining poses, one per call, until false.
  bool Flush(PoseFrame* out);

 private:
  void Emit(PoseFrame* out) const;

  bool enabled_;
  std::array<PoseFrame, 7> ring_;
  int count_ = 0;  // poses pushed
  int emitted_ = 0;
  int head_ = 0;  // next slot to write
};

}  // namespace posewatch
