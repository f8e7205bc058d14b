#pragma once
// The current action from the candidates' labels (the thesis counts
// candidates per action): a weighted vote per frame, smoothed over time so
// one odd frame does not flip the label.

#include <span>
#include <vector>

namespace posewatch {

class ActionLabeler {
 public:
  // LABELS: how many labels there are. TIME_CONSTANT in frames.
  ActionLabeler(int labels, double time_constant_frames);

  // One frame's vote: LABELS[i] of the candidates with WEIGHTS[i].
  void Vote(std::span<const int> labels, std::span<const double> weights);
  int label() const { return label_; }
  float confidence() const { return confidence_; }

 private:
  double alpha_;
  std::vector<double> score_;
  std::vector<double> frame_;
  bool started_ = false;
  int label_ = 0;
  float confidence_ = 0;
};

}  // namespace posewatch
