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

namespace posewatch {

// The thesis' taps sum to 1.001; they are applied normalised to 1 so a
// standing pose stays where it is.
inline constexpr std::array<double, 7> kThesisTaps = {0.006, 0.061, 0.242, 0.383,
                                                      0.242, 0.061, 0.006};
std::array<double, 7> NormalisedTaps();

struct FilteredPose {
  double time = 0;
  glm::dvec3 root_position{0.0};
  std::vector<glm::dquat> rotations;
  int label = 0;
  float confidence = 0;
  uint32_t missing_sites = 0;
};

class TemporalFilter {
 public:
  // ENABLED false: a pass-through with no latency.
  TemporalFilter(int joints, bool enabled);

  static constexpr int LatencyFrames() { return 3; }
  int latency() const { return enabled_ ? LatencyFrames() : 0; }

  // Returns true and fills OUT when a filtered pose is ready.
  bool Push(const FilteredPose& in, FilteredPose* out);
  // After the last Push: the remaining poses, one per call, until false.
  bool Flush(FilteredPose* out);

 private:
  void Emit(FilteredPose* out) const;

  bool enabled_;
  std::array<FilteredPose, 7> ring_;
  int count_ = 0;  // poses pushed
  int emitted_ = 0;
  int head_ = 0;  // next slot to write
};

}  // namespace posewatch
