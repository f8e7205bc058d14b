#include "server/surveillance/activity_timeline.h"

#include <array>

#include "common/sensors/wiimote_constants.h"

namespace posewatch {
namespace {

// A heel strike at the ankle, or at the trunk (SisFall's belt: 1.6-2.2 steps
// a second while walking, docs/surveillance.md).
constexpr double kStepPeak = 1.25 * wiimote::kStandardGravity;
constexpr double kStepRefractory = 0.35;  // s, per sensor

}  // namespace

bool IsUprightActivity(const std::string& label) {
  return label == "walk" || label == "run" || label == "climb" || label == "reach" ||
         label == "wave" || label == "lift" || label == "box" || label == "dance" ||
         label == "other" || label == "stand";
}

std::optional<ActivitySegment> ActivityTimeline::Push(double time, const std::string& label,
                                                      double confidence) {
  last_time_ = time;
  if (!current_) {
    current_ = ActivitySegment{label, time, time, confidence};
    confidence_sum_ = confidence;
    frames_ = 1;
    return std::nullopt;
  }
  if (label == current_->label) {
    candidate_.clear();
    current_->end = time;
    confidence_sum_ += confidence;
    ++frames_;
    return std::nullopt;
  }
  if (label != candidate_) {
    candidate_ = label;
    candidate_start_ = time;
    candidate_confidence_ = 0;
    candidate_frames_ = 0;
  }
  candidate_confidence_ += confidence;
  ++candidate_frames_;
  if (time - candidate_start_ < min_segment_) return std::nullopt;
  // The new activity has lasted: it began when it first appeared.
  Close(candidate_start_);
  ActivitySegment closed = closed_.back();
  current_ = ActivitySegment{candidate_, candidate_start_, time, 0};
  confidence_sum_ = candidate_confidence_;
  frames_ = candidate_frames_;
  candidate_.clear();
  return closed;
}

void ActivityTimeline::Close(double end) {
  current_->end = end;
  current_->confidence = frames_ ? confidence_sum_ / frames_ : 0;
  current_->steps = 0;
  for (double t : step_times_) current_->steps += t >= current_->start && t < end;
  closed_.push_back(*current_);
}

std::optional<ActivitySegment> ActivityTimeline::Finish() {
  if (!current_) return std::nullopt;
  Close(last_time_);
  current_.reset();
  return closed_.back();
}

void ActivityTimeline::PushStep(StepSensor sensor, double time, double a) {
  const bool above = a > kStepPeak;
  if (above && !above_[sensor] && time - last_step_[sensor] > kStepRefractory) {
    last_step_[sensor] = time;
    step_times_.push_back(time);
  }
  above_[sensor] = above;
}

ActivitySummary ActivityTimeline::Summarize() const {
  ActivitySummary s;
  std::vector<ActivitySegment> all = closed_;
  if (current_) {
    ActivitySegment open = *current_;
    open.end = last_time_;
    all.push_back(open);
  }
  for (size_t i = 0; i < all.size(); ++i) {
    const ActivitySegment& seg = all[i];
    s.seconds[seg.label] += seg.end - seg.start;
    if (seg.label == "walk") {
      s.walking_seconds += seg.end - seg.start;
      for (double t : step_times_) s.steps += t >= seg.start && t < seg.end;
    }
    if (i > 0 && all[i - 1].label == "sit" && IsUprightActivity(seg.label)) ++s.sit_to_stand;
  }
  return s;
}

}  // namespace posewatch
