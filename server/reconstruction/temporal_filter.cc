#include "server/reconstruction/temporal_filter.h"

#include <algorithm>

#include "server/reconstruction/pose_blend.h"

namespace posewatch {

std::array<double, 7> NormalisedTaps() {
  double sum = 0;
  for (double w : kThesisTaps) sum += w;
  std::array<double, 7> out;
  for (int k = 0; k < 7; ++k) out[k] = kThesisTaps[k] / sum;
  return out;
}

TemporalFilter::TemporalFilter(int joints, bool enabled) : enabled_(enabled) {
  for (PoseFrame& p : ring_) p.rotations.resize(joints);
}

// Slot of the pose pushed as number I (clamped to what exists).
void TemporalFilter::Emit(PoseFrame* out) const {
  const int center = emitted_;
  const auto slot = [&](int i) {
    i = std::clamp(i, 0, count_ - 1);
    return &ring_[i % 7];
  };
  const PoseFrame& c = *slot(center);
  out->time = c.time;
  out->label = c.label;
  out->confidence = c.confidence;
  out->missing_sites = c.missing_sites;
  out->root_position = glm::dvec3(0.0);
  static const std::array<double, 7> weights = NormalisedTaps();
  std::array<const PoseFrame*, 7> taps;
  for (int k = 0; k < 7; ++k) {
    taps[k] = slot(center + k - 3);
    out->root_position += taps[k]->root_position * weights[k];
  }
  std::array<glm::dquat, 7> q;
  for (size_t j = 0; j < out->rotations.size(); ++j) {
    for (int k = 0; k < 7; ++k) q[k] = taps[k]->rotations[j];
    out->rotations[j] = BlendRotation(q, weights);
  }
}

bool TemporalFilter::Push(const PoseFrame& in, PoseFrame* out) {
  if (!enabled_) {
    *out = in;
    return true;
  }
  PoseFrame& slot = ring_[head_];
  slot.time = in.time;
  slot.root_position = in.root_position;
  slot.label = in.label;
  slot.confidence = in.confidence;
  slot.missing_sites = in.missing_sites;
  std::copy(in.rotations.begin(), in.rotations.end(), slot.rotations.begin());
  head_ = (head_ + 1) % 7;
  ++count_;
  if (count_ <= LatencyFrames() + emitted_) return false;
  Emit(out);
  ++emitted_;
  return true;
}

bool TemporalFilter::Flush(PoseFrame* out) {
  if (!enabled_ || emitted_ >= count_) return false;
  Emit(out);
  ++emitted_;
  return true;
}

}  // namespace posewatch
