#pragma once
// One patient's live session in one process: its three parts joined.
//   CaptureIntake  the capture node's link, samples stored and acknowledged,
//                  merged into frames, takes (io thread)
//   TakePipeline   a take's reconstruction, surveillance and BVH (a thread
//                  of the ReconstructionPool, through a bounded queue)
//   ViewerRoom     viewers, alerts and status (io thread)
// The intake's output is queued for the pipeline; what the pipeline finds
// is stored in the history on its thread and posted to the room. A cluster
// runs the same parts in other processes (docs/cluster.md).

#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>

#include "proto/framed_socket.h"
#include "proto/vmc/vmc_sender.h"
#include "server/database/database_sets.h"
#include "server/session/capture_intake.h"
#include "server/session/reconstruction_pool.h"
#include "server/session/relay_inbox.h"
#include "server/session/session_options.h"
#include "server/session/take_pipeline.h"
#include "server/session/viewer_room.h"

namespace posewatch {

class Session : private ReconstructionPool::Task, private IntakeOutput, private TakeOutput {
 public:
  using Logger = std::function<void(const std::string&)>;
  // DBS gives the database of the remotes the capture node wears; it outlives the session.
  Session(asio::io_context& io, std::string id, DatabaseSets& dbs, SessionOptions options,
          Logger log);
  ~Session();

  const std::string& id() const { return id_; }

  // The capture link (see CaptureIntake).
  bool CaptureBusy(const std::string& credential) const { return intake_->CaptureBusy(credential); }
  // Whether a capture node's hello of RUN_ID wearing WORN can be welcomed
  // now (CaptureIntake::ReadBack): false, it must come back, for WHY.
  bool CaptureReadBack(uint64_t run_id, SiteMask worn, std::string* why) {
    return intake_->ReadBack(run_id, worn, why);
  }
  // This server does not hold the session's lease now (CaptureIntake::ForgetReadBack).
  void ForgetReadBack() { intake_->ForgetReadBack(); }
  wire::Welcome AttachCapture(std::shared_ptr<FramedSocket> socket, uint64_t run_id,
                              const std::string& credential, SiteMask worn);
  void OnSamples(FramedSocket* from, const wire::SampleBatch& batch) {
    intake_->OnSamples(from, batch);
  }
  void HeardFromCapture(FramedSocket* from) { intake_->HeardFromCapture(from); }
  void DetachCapture(FramedSocket* socket);

  // MAY_ACKNOWLEDGE: a clinic credential (the welcome tells the viewer).
  void AddViewer(std::shared_ptr<FramedSocket> socket, bool may_acknowledge);
  // Clinic staff BY, at viewer FROM, acknowledge or close an alert; every
  // viewer sees the change. Stored before anyone is shown it; an error
  // (nothing changed) otherwise. An alert raised at another server is
  // acknowledged there: FROM is told if no change comes back in time.
  Status OnAlertAck(const wire::AlertAck& ack, const std::string& by, FramedSocket* from);
  void RemoveViewer(FramedSocket* socket);
  size_t viewers() const { return room_->size(); }

  // Once a second: status to viewers, lost-remote alerts.
  void Tick();
  // Ends the take in progress (server shutdown): flushes and writes it.
  void Close();
  // Another server owns the session now (CaptureIntake::GiveUp).
  void GiveUpCapture(const std::string& why) { intake_->GiveUp(why); }
  bool capture_connected() const { return intake_->capture_connected(); }
  // Whether the capture node is here, or was within SECONDS with its take still open.
  bool CaptureWithin(double seconds) const {
    return intake_->in_take() && intake_->HeardWithin(seconds);
  }
  SessionCounters counters() const;

 private:
  // What the intake hands the pipeline, in order.
  struct Item {
    enum Kind { kStart, kFrame, kEnd } kind = kFrame;
    MergedFrame frame;
    bool live = true;               // false for frames rebuilt from a recording
    TakeStart start;                // kStart
    int64_t samples = 0;            // kEnd: how many the take holds
    std::function<void()> written;  // kEnd: run on the io thread once it is written
  };
  // From the intake (io thread): queued for the pipeline.
  void StartTake(TakeStart start) override;
  void PushFrame(const MergedFrame& frame, bool live) override;
  void EndTake(int64_t samples, std::function<void()> written) override;
  void Alert(const AlertEvent& event) override { Raise(event); }
  void StatusChanged() override { SendStatus(nullptr); }
  void Enqueue(Item item);
  // Backpressure starts over for a new capture link.
  void ReadAfresh();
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
  // Whether US (wall clock) is of today, moving today's totals on to a new day first.
  bool Today(int64_t us);
  // The session's status as viewers get it (the room adds its part).
  wire::Envelope MakeStatus();
  void SendStatus(FramedSocket* only);
  void Raise(const AlertEvent& event) { room_->Raise(event, intake_->recording_id()); }
  // Follows the relay while there are viewers here, or the capture node or
  // a take of it (for the acknowledgements made elsewhere), and lets it go otherwise.
  void FollowRelay();
  // What the relay brought (io thread): shown, unless the capture node is
  // here, whose server's own is what viewers see.
  void OnRelayed(Relayed relayed);

  asio::io_context& io_;
  const std::string id_;
  SessionOptions options_;
  Logger log_;  // prefixed with the session's id

  // io thread state
  SkeletonInfo skeleton_info_;      // the skeleton viewers and the VMC sender are told of
  std::unique_ptr<VmcSender> vmc_;  // an avatar tool's (SessionOptions::vmc), or none
  std::unique_ptr<CaptureIntake> intake_;
  std::unique_ptr<ViewerRoom> room_;
  bool lag_reported_ = false;
  // Today's (UTC) seconds by activity and by posture: the history's takes'
  // and this one's closed segments, from TODAY_START_US_ on.
  std::map<std::string, double> today_activity_, today_posture_;
  int64_t today_start_us_ = 0;
  uint64_t poses_at_last_tick_ = 0;
  double pose_rate_ = 0;
  // Acknowledgements sent to the server that raised the alert, until the
  // change comes back relayed.
  struct SentAck {
    std::string server;
    uint64_t id = 0;        // there
    uint64_t shown_id = 0;  // the viewers' here
    bool close = false;
    FramedSocket* from = nullptr;  // dropped when it leaves the room
    double deadline = 0;           // SteadySeconds()
  };
  std::vector<SentAck> sent_acks_;
  void AnswerLateAcks();  // the viewers whose acknowledgement got no answer in time
  std::unique_ptr<SessionRelay::Feed> relayed_;  // while followed (FollowRelay)
  bool follow_failed_ = false;                   // said once
  // What it delivered, for the io thread: 4,096 messages are 40 s of poses.
  std::shared_ptr<RelayInbox> relay_inbox_ = std::make_shared<RelayInbox>(4096);
  // Posted handlers hold it weakly: none runs once the session is gone.
  std::shared_ptr<char> alive_ = std::make_shared<char>();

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
