#include "server/reconstruction/action_labeler.h"

#include <algorithm>

namespace posewatch {

ActionLabeler::ActionLabeler(int labels, double time_constant_frames)
    : alpha_(1.0 / std::max(1.0, time_constant_frames)), score_(labels, 0.0), frame_(labels, 0.0) {}

void ActionLabeler::Vote(std::span<const int> labels, std::span<const double> weights) {
  std::fill(frame_.begin(), frame_.end(), 0.0);
  double total = 0;
  for (size_t i = 0; i < labels.size(); ++i) {
    frame_[labels[i]] += weights[i];
    total += weights[i];
  }
  if (total <= 0) return;
  const double a = started_ ? alpha_ : 1.0;
  started_ = true;
  for (size_t l = 0; l < score_.size(); ++l) score_[l] += a * (frame_[l] / total - score_[l]);
  label_ = static_cast<int>(std::max_element(score_.begin(), score_.end()) - score_.begin());
  confidence_ = static_cast<float>(score_[label_]);
}

}  // namespace posewatch
