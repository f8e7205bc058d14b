#pragma once
// One take of one patient, from merged sensor frames to what the clinic
// sees: the reconstruction (from the worn set's database once it is there;
// until then, or for good with one remote, the trunk's posture on the mean
// pose), the surveillance, and the take's BVH. No sockets, no threads, no
// history: what it finds goes to a TakeOutput, so the same pipeline serves
// a session in one process and a worker of a cluster. Called by one thread
// at a time.

#include <array>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/bvh/bvh_stream.h"
#include "common/motion/pose_recording.h"
#include "proto/wire_convert.h"
#include "server/database/database_sets.h"
#include "server/reconstruction/reconstructor.h"
#include "server/session/stream_merger.h"
#include "server/surveillance/surveillance_monitor.h"

namespace posewatch {

struct TakeStart {
  std::filesystem::path bvh_path;  // where the take's poses are written when it ends
  SensorSet worn;                  // the remotes of the take
  int64_t recording_id = 0;        // the history's row (0: none); handed back with what is found
};

// Where a take stands after a frame.
struct TakeProgress {
  double time = 0;  // the frame's, seconds since the take's first sample
  double reconstruction_seconds = 0, surveillance_seconds = 0;  // this frame's work
  double lag_seconds =
      0;  // how far the frame's pose is behind the capture node's send (live frames)
  const ActivitySegment* activity = nullptr;  // the one in progress, or none
  PostureSegment posture;                     // the one in progress (kUnknown: none)
  std::array<double, 4> posture_seconds{};    // this take's, by Posture
};

// What a take's pipeline reports, on the thread that runs it.
class TakeOutput {
 public:
  virtual ~TakeOutput() = default;
  // A pose as viewers receive it. RECEIVED_US: when the batch that completed
  // its frame arrived (0: none, e.g. the poses flushed at the end of a take).
  virtual void OnPose(std::shared_ptr<wire::Envelope> pose, int64_t received_us) = 0;
  virtual void OnAlert(const AlertEvent& event) = 0;
  // A closed activity or posture; START_US on the capture node's clock.
  virtual void OnSegment(int64_t recording_id, const ActivitySegment& segment,
                         int64_t start_us) = 0;
  virtual void OnPosture(int64_t recording_id, const PostureSegment& posture, int64_t start_us) = 0;
  virtual void OnProgress(const TakeProgress& progress) = 0;
  // The take is over. WRITTEN: its POSES are on disk as a BVH (a failure
  // is also an alert). SAMPLES: what the intake said the take holds.
  virtual void OnTakeEnded(int64_t recording_id, bool written, int64_t samples, int64_t poses) = 0;
};

struct TakePipelineOptions {
  ReconstructorOptions reconstructor;
  AlertRuleOptions alert_rules;
  double min_segment_seconds = 2.0;  // activity debouncing
  std::vector<std::string> labels;   // the default database's actions, by label index
};

class TakePipeline {
 public:
  using Logger = std::function<void(const std::string&)>;
  // DBS gives the worn set's database; it and OUT outlive the pipeline.
  TakePipeline(DatabaseSets& dbs, TakePipelineOptions options, TakeOutput& out, Logger log);

  // A take begins (one in progress is dropped unwritten: End it first).
  void Start(const TakeStart& start);
  // LIVE: a frame of the stream now; otherwise one rebuilt from a recording
  // (after a restart), which only restores the state: its poses go into the
  // BVH, but its alerts and segments were reported before.
  void Push(const MergedFrame& frame, bool live);
  // Flushes the reconstruction, closes the surveillance, writes the BVH.
  void End(int64_t samples);
  bool in_take() const { return monitor_ != nullptr; }

 private:
  // FROM: the frame that completed the pose.
  void Emit(const PoseFrame& pose, const MergedFrame& from, bool live);
  void ReportSegment(const std::optional<ActivitySegment>& closed, bool live);
  void ReportPosture(const PostureSegment& posture);
  // The worn set's reconstruction, once its database is there.
  void MakeReconstruction();

  DatabaseSets& dbs_;
  const MotionDatabase& db_;  // the default set's: the skeleton of every pose
  TakePipelineOptions options_;
  TakeOutput& out_;
  Logger log_;

  std::shared_ptr<const MotionDatabase> set_db_;  // the worn set's, held while rec_ uses it
  std::unique_ptr<Reconstructor> rec_, trunk_;
  SensorSet worn_;
  bool reconstruct_ = false;  // the worn set can be reconstructed (and rec_ is not made yet)
  // The take's BVH, written as it goes (a take lasts hours); what went wrong
  // with it, said at the take's end.
  std::unique_ptr<PoseChannels> channels_;
  std::unique_ptr<BvhStream> bvh_;
  std::string bvh_error_;
  int64_t poses_ = 0;
  std::unique_ptr<SurveillanceMonitor> monitor_;
  std::filesystem::path bvh_path_;
  int64_t recording_id_ = 0;
  int64_t take_start_us_ = 0;  // capture node clock at the take's first frame
  PoseFrame pose_, trunk_pose_;
  uint64_t sequence_ = 0;
  std::vector<glm::dquat> rotations_;
  glm::dvec3 root_{0.0};
  std::vector<AlertEvent> alerts_;
};

}  // namespace posewatch
