#pragma once
// The capture side of one patient's session: the capture node's link, its
// sample batches deduplicated by sequence (a resend that differs from what
// is stored is an impostor), written to the take's capture log and
// acknowledged once synced, merged into sensor frames, and the takes they
// make: one per run of the node and set of remotes, carried on after a
// server restart. What it makes goes, in order, to an IntakeOutput. On the
// io_context's thread.

#include <atomic>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/util/rate_limit.h"
#include "proto/framed_socket.h"
#include "proto/sample_log.h"
#include "server/session/session_options.h"
#include "server/session/stored_samples.h"
#include "server/session/take_pipeline.h"

namespace posewatch {

class IntakeOutput {
 public:
  virtual ~IntakeOutput() = default;
  virtual void StartTake(TakeStart start) = 0;
  // LIVE: false for frames rebuilt from a recording after a restart.
  virtual void PushFrame(const MergedFrame& frame, bool live) = 0;
  // WRITTEN runs on the io thread once the take's pipeline is done with it.
  virtual void EndTake(int64_t samples, std::function<void()> written) = 0;
  virtual void Alert(const AlertEvent& event) = 0;
  // The capture side's part of the status changed (a link, a take's end).
  virtual void StatusChanged() = 0;
};

class CaptureIntake {
 public:
  using Logger = std::function<void(const std::string&)>;
  // DEFAULT_DB: the set a node that does not say its remotes wears. OPTIONS
  // and OUT outlive the intake.
  CaptureIntake(asio::io_context& io, std::string session_id, const MotionDatabase& default_db,
                const SessionOptions& options, IntakeOutput& out, Logger log);
  // A read in progress is told to write nothing more, and waited for.
  ~CaptureIntake() { ++read_generation_; }

  // Whether a capture node with credential CREDENTIAL must be refused: one
  // capture node per patient, so another device is refused while the
  // capture link is open; the same device resuming is not.
  bool CaptureBusy(const std::string& credential) const;
  // Whether a capture node's hello of run RUN_ID, wearing WORN (none: not
  // said), can be welcomed now. A run new here is resumed from what is
  // stored of it (its capture logs, and what the replica holds), and reading
  // that back takes seconds for a long run: it is read on a thread of its
  // own, which the io thread waits for SessionOptions::read_back_wait_seconds
  // at most. Nor can a hello that would end the take being rebuilt (another
  // run, other remotes): the rest of it would be rebuilt at once, on the io
  // thread and queued whole. False: the node is refused, comes back, and is
  // welcomed once it can be; WHY says what it waits for.
  bool ReadBack(uint64_t run_id, SiteMask worn = {}, std::string* why = nullptr);
  // This server does not hold the session's lease now: what was read of a
  // run is not used (another server may store more of it meanwhile).
  void ForgetReadBack();
  // A capture node said hello: it replaces any earlier link of its device.
  // WORN: the sites it has remotes at (none: a node from before the hello
  // said them, which may send any site and is reconstructed as the default
  // set); a take is of one set, so another set starts a new take.
  wire::Welcome AttachCapture(std::shared_ptr<FramedSocket> socket, uint64_t run_id,
                              const std::string& credential, SiteMask worn);
  void OnSamples(FramedSocket* from, const wire::SampleBatch& batch);
  // Any message from the capture link (samples or heartbeat): it is alive.
  void HeardFromCapture(FramedSocket* from);
  // Whether SOCKET was the capture link.
  bool DetachCapture(FramedSocket* socket);
  // Backpressure from the pipeline: the link is not read meanwhile (and is
  // sent heartbeats, so the node does not take the pause for a dead server).
  void PauseReading();
  void ResumeReading();

  // Once a second: lost and returning remotes, a silent capture node.
  void Tick();
  // Ends the take in progress (server shutdown); false when there is none
  // to wait for. A take still being rebuilt is left as a crash leaves it,
  // whole in its log, for the next start to rebuild: not rebuilt at once.
  bool Close();
  // Another server owns the session now: the capture link is refused for
  // WHY (ERROR_BUSY: the node goes on to that server) and the take ends,
  // once rebuilt if it is being rebuilt (a piece at a time, without the node).
  void GiveUp(const std::string& why);
  // Another server has the capture node now (its status came through the
  // relay): a take left open here ends, and a capture_offline raised for it
  // is answered, so the clinic is not told of a patient lost who is watched
  // elsewhere. Nothing, while the node is here, was heard here less than the
  // offline alert's time ago, or no take is open.
  void MovedTo(const std::string& server);
  // Whether the capture link is open, or was within SECONDS.
  bool HeardWithin(double seconds) const;
  // Seconds a resumed take has been rebuilt for, the node's samples unread
  // meanwhile (0: none is).
  double RebuildingFor() const;

  bool in_take() const { return merger_ != nullptr; }
  bool capture_connected() const { return capture_ != nullptr; }
  // The take's newest sample, seconds since its first (0: no take): alerts' time.
  double newest_seconds() const { return merger_ ? merger_->newest_seconds() : 0; }
  // The history's row of the take (0: none), for the alerts raised meanwhile.
  int64_t recording_id() const { return recording_id_; }
  // Adds the link, the remotes and whether the take has ended to STATUS.
  void DescribeCapture(wire::SessionStatus* status) const;
  // Samples, batches and the capture stages' seconds; the rest is left as it is.
  void AddCounters(SessionCounters* counters) const;

 private:
  // What is stored of one run, read back and scanned for Resume off the io thread.
  struct StoredRun {
    uint64_t run_id = 0;
    uint64_t generation = 0;                   // read_generation_ when it was asked for
    std::vector<std::filesystem::path> takes;  // the run's folders here, oldest first
    std::filesystem::path newest;              // the session's newest folder
    ReplicatedRun replicated;                  // what the replica holds of the run
    std::optional<Error> unreadable;           // the replica could not be read
    std::string not_taken_over;                // why the replica's take could not be written here
    int64_t recording_id = 0;                  // the history's row of the take carried on (0: none)
    std::vector<std::string> unreadable_logs;  // the takes whose logs cannot be read back, why
    // Batches of the logs that the replica lacks (an earlier server may
    // have died before replicating them), with what was restored before and after each.
    struct Unreplicated {
      wire::SampleBatch batch;
      SampleIntake before, after;
      int64_t in_take;  // samples of its take up to it
      bool carried_on;  // of the newest take
    };
    // What the logs' samples hold: positions and clock, the fingerprints of
    // the newest, what the older takes hold, the invalid ones skipped.
    struct Scanned {
      SampleIntake restored;
      StoredSamples fingerprints;
      SitePositions before_newest{};
      uint64_t skipped = 0, skipped_in_newest = 0;
      std::string first_bad;
      std::vector<Unreplicated> unreplicated;
    } scanned;
    // The newest take, when it is this run's and its log was read: where
    // the log goes on (SampleLogWriter::Continue), and what it holds.
    struct CarriedOn {
      size_t good_bytes = 0, file_bytes = 0;
      bool torn_tail = false;
      size_t batches = 0;
      int64_t samples = 0;
    };
    std::optional<CarriedOn> carried_on;
    double read_s = 0;  // SteadySeconds() once read
  };
  // Reads back what is stored of run RUN_ID, and writes the replica's take
  // here if it is only there. On a thread of its own: it reads the data
  // folder, the history and REPLICA (which may be used by the io thread
  // meanwhile), may write a new take's folder and history row, and logs; it
  // changes no member. Asked for at GENERATION: once it is not read_generation_,
  // it writes nothing more, and what it wrote is no take.
  StoredRun ReadStored(uint64_t run_id, SampleReplica* replica, uint64_t generation) const;
  // Adds what the log of TAKE holds to STORED's scan (the replica's copy
  // read: REPLICATED), reading it a record at a time; an error, and
  // nothing added, when it cannot be read to its end.
  static Status ScanTake(const std::filesystem::path& take, bool replicated, StoredRun& stored);
  // What ReadBack read of RUN_ID, or (none read) what is read now.
  StoredRun TakeStored(uint64_t run_id);
  // The read in progress, if it is done within WAIT: kept in read_, unless stale.
  void CollectRead(std::chrono::duration<double> wait);
  // A new take in a new folder, or (DIR) one that an earlier server left
  // unfinished, whose capture log LOGGED was just read back.
  void StartTake(std::filesystem::path dir, const StoredRun::CarriedOn* logged = nullptr);
  // After a server restart: what this run already delivered (STORED).
  // An error: what the replica holds cannot be read (the node is refused).
  Status Resume(StoredRun stored);
  // A folder for a new take of RUN_ID, known to the history (its row in *RECORDING_ID).
  std::filesystem::path NewTakeDir(uint64_t run_id, int64_t* recording_id) const;
  // The run's take as another server left it in the replica, written as a
  // take of this server's for Resume to carry on, a batch at a time as the
  // replica is read. It is written in a staging folder (a dot's, which is
  // no take), and becomes a take of the run, known to the history, only
  // once its log is whole: a takeover cut short leaves nothing, and is done again.
  struct TakenOver {
    std::filesystem::path staging;
    SampleLogWriter log;
  };
  Result<std::unique_ptr<TakenOver>> BeginTakeOver(uint64_t run_id) const;
  // The take's folder, and its history row in *RECORDING_ID.
  // Nothing, with no error, when the read became stale (GENERATION) meanwhile.
  Result<std::optional<std::filesystem::path>> EndTakeOver(uint64_t run_id, TakenOver& taken,
                                                           size_t batches, uint64_t generation,
                                                           int64_t* recording_id) const;
  void AbandonTakeOver(TakenOver& taken) const;
  // Flushes the merger; once the take is written, ACK (when set) goes to ACK_TO.
  void EndTake(std::weak_ptr<FramedSocket> ack_to, const wire::Envelope* ack);
  // The next piece of a resumed take's frames (Rebuild), then the next one
  // posted, while the pipeline keeps up; the capture link is read once all are in.
  void RebuildStep();
  void PostRebuildStep();  // unless one is posted already
  // All of what is left at once: the take ends, or a sample comes meanwhile.
  void FinishRebuild();
  // Merges the resumed take's next SAMPLES samples, read from its log; once
  // all are in, the link is read.
  void Rebuilt(size_t samples);
  // Appends UNLOGGED (FRESH less what the log holds already) to the capture
  // log (opening it again after a failure), and sends FRESH to the replica;
  // NEXT: the intake with it.
  Status Store(const wire::SampleBatch& unlogged, const wire::SampleBatch& fresh,
               const SampleIntake& next);
  // Makes what is stored durable; then it may be acknowledged.
  Status Sync();
  // What is durable moves on to what both the synced log and the replica hold.
  Status Replicated();
  // The replica said it holds more (io thread): acknowledged, if it moves.
  void OnReplicaChanged();
  // The end of the take, all of it durable: written, then acknowledged.
  void AcknowledgeEnd();
  // AcknowledgeEnd, if the take's end waits and all of it is durable now.
  bool EndIfDurable();
  // The replica of the session's samples, unless it is open or there is none.
  Status OpenReplica();
  // What is not durable may be lost: forgotten, so that the node (which
  // still holds it) sends it again. LOG_INTACT: only the replica failed, so
  // what the capture log holds is not logged (nor merged) again.
  void RollBack(bool log_intact);
  void ScheduleSync();
  void SendAck();  // what is durable, to the capture node
  // Storage failed: alert, acknowledge nothing more, tell the node why.
  void StorageFailed(const Error& error);
  // What is durable moved on: a storage failure is over (alerted).
  void StoredAgain();
  void RefuseCapture(wire::ErrorCode code, const std::string& why);
  // A sample that differs from the one stored under its sequence: another
  // device sends under this node's credential. Alerted once a run; refused.
  void Conflict(const std::string& why);
  void Raise(const std::string& kind, AlertSeverity severity, const std::string& message);
  // What is durably stored, per site.
  wire::Ack Positions() const;

  const std::string id_;
  const MotionDatabase& db_;
  const SessionOptions& options_;
  IntakeOutput& out_;
  Logger log_;

  std::shared_ptr<FramedSocket> capture_;
  uint64_t run_id_ = 0;
  std::string capture_credential_;  // the device of the capture link
  StoredSamples stored_;            // the run's newest samples, to tell resends from impostors
  bool conflict_reported_ = false;  // capture_conflict raised for this run
  // Each take is a folder, a log, a BVH and a history row: a node that ends
  // takes as fast as it starts them would fill the disk and the history.
  static constexpr double kTakeBurst = 20, kTakeSeconds = 30;
  bool TakeAllowed();  // one more take now (it is counted)
  // What a node wears: WORN, or the default set for one that says nothing.
  SiteMask WornOrDefault(SiteMask worn) const;
  RateLimit takes_{kTakeBurst, 1 / kTakeSeconds, 0};
  bool take_flood_reported_ = false;
  SiteMask worn_;               // its remotes
  SampleIntake intake_;         // what the capture log holds
  SampleIntake durable_;        // what of it is synced: what acknowledgements say
  wire::SampleBatch fresh_;     // reused for each batch's new samples
  wire::SampleBatch unlogged_;  // of them, those the log lacks (when not all)
  // The newest sample per site in the run's capture logs: after the replica
  // failed, the node resends what they hold (to be replicated).
  SitePositions logged_{};
  std::unique_ptr<StreamMerger> merger_;
  // A resumed take's samples, merged into frames a piece at a time so that
  // a long take is not queued for the pipeline whole (an hour of it is
  // 360,000 frames, about 1 KB each). The capture link waits meanwhile.
  struct Rebuild {
    uint64_t run_id = 0;
    SampleLogReader log;   // as it was resumed: what is appended since is live
    SitePositions merged;  // the newest sample merged per site: a sample logged twice is once
    double started_s = 0;  // SteadySeconds()
  };
  std::unique_ptr<Rebuild> rebuild_;
  struct TakeoverFailed {
    uint64_t run_id = 0;
    double at_s = 0;  // SteadySeconds()
    std::string why;
  };
  std::optional<TakeoverFailed> takeover_failed_;  // the last, tried again after a while
  bool end_when_rebuilt_ = false;                  // given up meanwhile
  bool rebuild_step_posted_ = false;
  SampleLogWriter capture_log_;
  asio::steady_timer sync_timer_;
  asio::io_context& io_;
  // The replica (SessionOptions::replicas), once open; batches stored and
  // not yet replicated wait, with what is durable once they are.
  std::unique_ptr<SampleReplica> replica_;
  struct Awaiting {
    uint64_t number;  // the replica's
    SampleIntake intake;
    int64_t take_samples;
    uint64_t take;  // takes_started_ when it was stored (0: an older take's)
  };
  std::deque<Awaiting> awaiting_;
  uint64_t published_ = 0;    // the replica's number of the newest batch stored
  uint64_t synced_upto_ = 0;  // of them, the newest in the synced log
  uint64_t takes_started_ = 0;
  bool end_pending_ = false;  // the take's end waits for the replica
  // Posted handlers hold it weakly: none runs once the intake is gone.
  std::shared_ptr<char> alive_ = std::make_shared<char>();
  bool sync_pending_ = false;
  bool storage_failed_ = false;      // until a write succeeds again
  bool paused_ = false;              // the capture link is not read (PauseReading)
  int64_t take_samples_ = 0;         // samples in this take's capture log
  int64_t synced_take_samples_ = 0;  // of them, synced
  std::filesystem::path take_dir_;
  int64_t recording_id_ = 0;
  SiteMask reported_missing_;
  // The last message from a capture link, open or gone since (0: none yet).
  double capture_heard_s_ = 0;  // SteadySeconds()
  bool offline_reported_ = false;
  bool take_ended_ = false;

  // How long a run read back waits for its node's next hello: a node
  // refused busy comes back within 0.5 s, after its other servers.
  static constexpr double kReadKeptSeconds = 10;
  // Counts the times the session was given up, or its lease was not held,
  // and the intake's end: a read of before is not used (another server may
  // have stored more since), and writes nothing more.
  std::atomic<uint64_t> read_generation_{0};  // read by the reading thread too
  // ReadBack's read in progress; what it read, once done. Declared after
  // everything ReadStored uses: its destructor waits for the read.
  std::future<StoredRun> reading_;
  std::optional<StoredRun> read_;

  // Written here, read by any thread (counters()).
  mutable std::mutex counters_mutex_;
  SessionCounters counters_;
  double decoded_before_ = 0;  // decode seconds of earlier capture links
};

}  // namespace posewatch
