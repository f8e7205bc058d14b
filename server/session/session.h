#pragma once
// One patient's live session in one process. It is the capture intake
// (the node's streams deduplicated by sequence, logged, acknowledged,
// merged into sensor frames, a take resumed after a restart), and it joins
// that to the take's pipeline (reconstruction, surveillance, BVH; on the
// pool's threads) and the viewer room (poses, alerts and status to every
// viewer through bounded queues). A recording per take (capture log +
// reconstructed BVH) goes in the data folder:
//   DATA/SESSION/YYYYMMDDTHHMMSSZ-RUN/capture.pwlog, poses.bvh
// Everything but the pipeline runs on the io_context's thread.

#include <condition_variable>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>

#include "common/util/latency_histogram.h"
#include "proto/framed_socket.h"
#include "proto/sample_log.h"
#include "proto/vmc/vmc_sender.h"
#include "proto/wire_convert.h"
#include "server/database/database_sets.h"
#include "server/history/history_store.h"
#include "server/session/reconstruction_pool.h"
#include "server/session/sample_intake.h"
#include "server/session/stored_samples.h"
#include "server/session/stream_merger.h"
#include "server/session/take_pipeline.h"
#include "server/session/viewer_room.h"

namespace posewatch {

struct SessionOptions {
  ReconstructorOptions reconstructor;
  MergerOptions merger;
  AlertRuleOptions alert_rules;
  double min_segment_seconds = 2.0;  // activity debouncing
  double lag_alert_seconds = 1.0;    // the reconstruction this far behind: an alert
  HistoryStore* history = nullptr;   // optional; outlives the session
  double offline_alert_seconds = 5;  // no capture node for this long: an alert
  std::filesystem::path data_dir;
  IntakeLimits intake;
  // Samples are acknowledged once fsynced: the capture log is synced this
  // long after the first unsynced batch, and every batch since is acknowledged.
  double sync_interval_seconds = 0.05;
  // Frames waiting for the reconstruction; beyond this the capture node's
  // link stops being read until half of them are done (the node is sent
  // heartbeats meanwhile, so it does not take the pause for a dead server).
  size_t max_queued_frames = 4096;
  // The threads that reconstruct (shared by the server's sessions; none: the
  // session runs a pool of one of its own). Outlives the session.
  ReconstructionPool* pool = nullptr;
  // HOST[:PORT] of an avatar tool that gets this session's poses over VMC too.
  std::string vmc;
};

// Where a session's time goes: seconds of work by stage since it began
// (steady clock, on the thread doing it, so a thread that is preempted
// counts the wait too). The io thread decodes, admits, stores, syncs,
// merges, broadcasts poses and sends status; a pool thread reconstructs
// (with making, recording and posting each pose, and the history's
// segment rows) and runs the surveillance.
struct StageSeconds {
  double decode = 0, intake = 0, store = 0, sync = 0, merge = 0;
  double reconstruction = 0, surveillance = 0;
  double broadcast = 0, status = 0;
  // Calls F(name, seconds) for every stage, in the order of the data.
  template <class F>
  void ForEach(F&& f) const {
    for (const auto& [name, seconds] : {std::pair{"decode", decode},
                                        {"intake", intake},
                                        {"store", store},
                                        {"sync", sync},
                                        {"merge", merge},
                                        {"reconstruction", reconstruction},
                                        {"surveillance", surveillance},
                                        {"broadcast", broadcast},
                                        {"status", status}}) {
      f(name, seconds);
    }
  }
};

struct SessionCounters {
  uint64_t samples = 0, duplicates = 0, refused = 0, frames = 0, poses = 0, dropped_poses = 0;
  uint64_t batches = 0;
  size_t peak_queue = 0;   // frames that waited for the reconstruction at once
  double worst_lag_s = 0;  // how far the reconstruction fell behind the stream
  StageSeconds stages;
  // From the arrival of the batch that completed a pose's frame to the pose
  // going out to viewers: the server's own part of the latency.
  LatencyHistogram pose_latency;
};

class Session : private ReconstructionPool::Task, private TakeOutput {
 public:
  using Logger = std::function<void(const std::string&)>;
  // DBS gives the database of the remotes the capture node wears; it outlives the session.
  Session(asio::io_context& io, std::string id, DatabaseSets& dbs, SessionOptions options,
          Logger log);
  ~Session();

  const std::string& id() const { return id_; }

  // Whether a capture node with credential CREDENTIAL must be refused: one
  // capture node per patient, so another device is refused while this
  // session's capture link is open; the same device resuming is not.
  bool CaptureBusy(const std::string& credential) const;
  // A capture node said hello: it replaces any earlier link of its device.
  // WORN: the sites it has remotes at (none: a node from before the hello
  // said them, which may send any site and is reconstructed as the default
  // set); a take is of one set, so another set starts a new take.
  wire::Welcome AttachCapture(std::shared_ptr<FramedSocket> socket, uint64_t run_id,
                              const std::string& credential, SiteMask worn);
  void OnSamples(FramedSocket* from, const wire::SampleBatch& batch);
  // Any message from the capture link (samples or heartbeat): it is alive.
  void HeardFromCapture(FramedSocket* from);
  void DetachCapture(FramedSocket* socket);

  // MAY_ACKNOWLEDGE: a clinic credential (the welcome tells the viewer).
  void AddViewer(std::shared_ptr<FramedSocket> socket, bool may_acknowledge);
  // Clinic staff BY acknowledge or close an alert; every viewer sees the change.
  // Stored before anyone is shown it; an error (nothing changed) otherwise.
  Status OnAlertAck(const wire::AlertAck& ack, const std::string& by);
  void RemoveViewer(FramedSocket* socket);
  size_t viewers() const { return room_->size(); }

  // Once a second: status to viewers, lost-remote alerts.
  void Tick();
  // Ends the take in progress (server shutdown): flushes and writes it.
  void Close();
  SessionCounters counters() const;

 private:
  // What the intake hands the pipeline, in order.
  struct Item {
    enum Kind { kStart, kFrame, kEnd } kind = kFrame;
    MergedFrame frame;
    bool live = true;                    // false for frames rebuilt from a recording
    TakeStart start;                     // kStart
    std::weak_ptr<FramedSocket> ack_to;  // kEnd: who gets ACK once the take is written
    wire::Ack ack;
    int64_t samples = 0;  // kEnd: how many the take holds
  };
  // A new take in a new folder, or (DIR) one that an earlier server left unfinished.
  void StartTake(std::filesystem::path dir);
  // After a server restart: what this run already delivered, from its recordings.
  void Resume();
  // Flushes the merger; the worker writes the take, then sends ACK to ACK_TO.
  void EndTake(std::weak_ptr<FramedSocket> ack_to, const wire::Ack& ack);
  // Appends FRESH to the capture log (opening it again after a failure).
  Status Store(const wire::SampleBatch& fresh);
  // Makes what is stored durable; then it may be acknowledged.
  Status Sync();
  void ScheduleSync();
  void SendAck();  // what is durable, to the capture node
  // Storage failed: alert, acknowledge nothing more, tell the node why.
  void StorageFailed(const Error& error);
  void RefuseCapture(wire::ErrorCode code, const std::string& why);
  void Enqueue(Item item);
  void EnqueueFrame(const MergedFrame& frame, bool live = true);
  // The pool's step: the next queued item, on one of its threads.
  void RunOne() override;
  bool HasWork() const override;
  void Process(const Item& item);
  // What the pipeline finds (on a pool thread): stored, and posted to the io thread.
  void OnPose(std::shared_ptr<wire::Envelope> pose, int64_t received_us) override;
  void OnAlert(const AlertEvent& event) override;
  void OnSegment(int64_t recording_id, const ActivitySegment& segment, int64_t start_us) override;
  void OnPosture(int64_t recording_id, const PostureSegment& posture, int64_t start_us) override;
  void OnProgress(const TakeProgress& progress) override;
  void OnTakeEnded(int64_t recording_id, bool written, int64_t samples, int64_t poses) override;
  // The session's status as viewers get it (the room adds its part).
  wire::Envelope MakeStatus();
  void SendStatus(FramedSocket* only);
  void Raise(const AlertEvent& event) { room_->Raise(event, recording_id_); }
  void Raise(const std::string& kind, AlertSeverity severity, const std::string& message) {
    Raise(AlertEvent{kind, severity, merger_ ? merger_->newest_seconds() : 0, message, {}});
  }
  // What is durably stored, per site.
  wire::Ack Positions() const;

  asio::io_context& io_;
  const std::string id_;
  DatabaseSets& dbs_;
  const MotionDatabase& db_;  // the default set's: the skeleton viewers are told of
  SessionOptions options_;
  Logger log_;

  // io thread state
  std::shared_ptr<FramedSocket> capture_;
  uint64_t run_id_ = 0;
  std::string capture_credential_;  // the device of the capture link
  SkeletonInfo skeleton_info_;      // the skeleton viewers and the VMC sender are told of
  std::unique_ptr<VmcSender> vmc_;  // an avatar tool's (SessionOptions::vmc), or none
  StoredSamples stored_;            // the run's newest samples, to tell resends from impostors
  bool conflict_reported_ = false;  // capture_conflict raised for this run
  SiteMask worn_;                   // its remotes
  SampleIntake intake_;             // what the capture log holds
  SampleIntake durable_;            // what of it is synced: what acknowledgements say
  wire::SampleBatch fresh_;         // reused for each batch's new samples
  double decoded_before_ = 0;       // decode seconds of earlier capture links
  std::unique_ptr<StreamMerger> merger_;
  SampleLogWriter capture_log_;
  asio::steady_timer sync_timer_;
  bool sync_pending_ = false;
  bool storage_failed_ = false;      // until a write succeeds again
  int64_t take_samples_ = 0;         // samples in this take's capture log
  int64_t synced_take_samples_ = 0;  // of them, synced
  std::filesystem::path take_dir_;
  std::unique_ptr<ViewerRoom> room_;
  int64_t recording_id_ = 0;
  bool lag_reported_ = false;
  SiteMask reported_missing_;
  // The last message from a capture link, open or gone since (0: none yet).
  double capture_heard_s_ = 0;  // SteadySeconds()
  bool offline_reported_ = false;
  bool take_ended_ = false;
  uint64_t poses_at_last_tick_ = 0;
  double pose_rate_ = 0;

  // Used by one pool thread at a time.
  std::unique_ptr<TakePipeline> pipeline_;
  std::unique_ptr<ReconstructionPool> own_pool_;  // when the options give none

  // shared with the pool's threads
  mutable std::mutex mutex_;
  std::condition_variable wake_;  // an item is done
  std::deque<Item> queue_;
  bool intake_paused_ = false;  // the capture link is not read: too many frames queued
  SessionCounters counters_;
  wire::ActivitySegment current_activity_;
  PostureSegment posture_;                   // the one in progress
  std::array<double, 4> posture_seconds_{};  // this take's, by Posture
  double lag_s_ = 0;
};

}  // namespace posewatch
