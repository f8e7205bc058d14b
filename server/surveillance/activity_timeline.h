#pragma once
// Per-frame action labels become activity segments ("walk 10:02:13-10:03:40"):
// a new label must hold for MIN_SEGMENT seconds before it starts a segment
// (from when it first appeared), so one mislabelled frame never splits one.
// Also counts what a clinician asks for: time per activity, sit-to-stand
// transitions, walking time, and steps (peaks of the ankle accelerations,
// or of the trunk's when no ankle remote is worn, while walking).

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace posewatch {

struct ActivitySegment {
  std::string label;
  double start = 0, end = 0;  // seconds
  double confidence = 0;      // mean over the segment's frames
  int steps = 0;              // ankle steps within it
};

struct ActivitySummary {
  std::map<std::string, double> seconds;  // per activity
  int sit_to_stand = 0;
  double walking_seconds = 0;
  int steps = 0;
};

class ActivityTimeline {
 public:
  explicit ActivityTimeline(double min_segment_seconds = 2.0) : min_segment_(min_segment_seconds) {}

  // One labelled frame. Returns a segment when one has just closed.
  std::optional<ActivitySegment> Push(double time, const std::string& label, double confidence);
  // Where steps are counted from: each foot, or the trunk (every step).
  enum StepSensor { kLeftAnkle, kRightAnkle, kTrunk, kStepSensors };
  // One accelerometer magnitude (m/s^2) for the step count.
  void PushStep(StepSensor sensor, double time, double accel_magnitude);
  // Closes the open segment (end of the session).
  std::optional<ActivitySegment> Finish();

  const std::vector<ActivitySegment>& segments() const { return closed_; }
  const std::optional<ActivitySegment>& current() const { return current_; }
  ActivitySummary Summarize() const;

 private:
  void Close(double end);

  double min_segment_;
  std::optional<ActivitySegment> current_;
  double confidence_sum_ = 0;
  int frames_ = 0;
  std::string candidate_;
  double candidate_start_ = 0, candidate_confidence_ = 0;
  int candidate_frames_ = 0;
  double last_time_ = 0;
  std::vector<ActivitySegment> closed_;
  // Steps: a peak above the threshold, at most one per refractory period per sensor.
  std::array<double, kStepSensors> last_step_{-1e9, -1e9, -1e9};
  std::array<bool, kStepSensors> above_{};
  std::vector<double> step_times_;
};

// Labels that count as being on one's feet after sitting.
bool IsUprightActivity(const std::string& label);

}  // namespace posewatch
