#include "server/session/session.h"

#include <algorithm>

#include "common/util/log_text.h"
#include "common/util/steady_seconds.h"

namespace posewatch {
namespace {

// A relayed acknowledgement comes back in milliseconds while the server
// that raised the alert is there; this long without, it is not.
constexpr double kAckAnswerSeconds = 5;
// Waiting at once, per viewer and per session: clinic staff acknowledge
// one at a time, and one viewer must not hold up the others.
constexpr size_t kSentAcksPerViewer = 8;
constexpr size_t kSentAcks = 64;

}  // namespace

Session::Session(asio::io_context& io, std::string id, DatabaseSets& dbs, SessionOptions options,
                 Logger log)
    : io_(io),
      id_(std::move(id)),
      options_(std::move(options)),
      // Every line of the session and its parts says whose it is.
      log_([log = std::move(log), prefix = "session " + id_ + ": "](const std::string& line) {
        log(prefix + line);
      }) {
  Today(WallClockMicros());  // the day so far, from the history
  // The default set's skeleton is every pose's, whatever the remotes worn.
  const MotionDatabase& db = dbs.default_db();
  SkeletonInfo& info = skeleton_info_;
  info.skeleton = db.skeleton;
  info.metres_per_unit = db.mapping.metres_per_unit;
  info.frame_rate = db.params.rate;
  Result<std::unique_ptr<Reconstructor>> probe = Reconstructor::Create(db, options_.reconstructor);
  if (probe) {
    info.action_labels = (*probe)->labels();
    info.filter_latency_frames = (*probe)->LatencyFrames();
  }
  info.name = db.mapping.name;
  info.humanoid = db.joints.humanoid;
  info.t_pose = db.t_pose;  // avatar tools (VMC) take rotations from it
  if (info.t_pose.empty()) log_("no VMC for this rig: " + db.t_pose_error);
  wire::Envelope skeleton;
  DescribeSkeleton(info, skeleton.mutable_skeleton());
  room_ = std::make_unique<ViewerRoom>(id_, std::move(skeleton), options_.history, log_);
  if (options_.relay) {
    room_->RelayTo([this](const wire::Envelope& e, std::string_view encoded) {
      // The status only from the server with the capture node: a take stays
      // open for a node that went elsewhere, and its "no capture node" would
      // stand beside the new server's. Its alerts (a node gone silent), the
      // poses its pipeline still makes, and changes to alerts raised here
      // (acknowledged from elsewhere) from any.
      const bool change = e.has_alert() && e.alert().state() != wire::ALERT_OPEN;
      if (intake_->capture_connected() || e.has_pose() || change ||
          (e.has_alert() && intake_->in_take())) {
        options_.relay->Publish(id_, encoded);
      }
    });
  }
  TakePipelineOptions take;
  take.reconstructor = options_.reconstructor;
  take.alert_rules = options_.alert_rules;
  take.min_segment_seconds = options_.min_segment_seconds;
  take.labels = info.action_labels;
  intake_ = std::make_unique<CaptureIntake>(io_, id_, db, options_,
                                            static_cast<IntakeOutput&>(*this), log_);
  pipeline_ =
      std::make_unique<TakePipeline>(dbs, std::move(take), static_cast<TakeOutput&>(*this), log_);
  if (!options_.vmc.empty()) {
    // A numeric address (resolved by the server at start): no lookup here.
    Result<std::unique_ptr<VmcSender>> vmc = VmcSender::Open(options_.vmc);
    if (vmc) vmc_ = std::move(*vmc);
    log_(vmc ? "poses also go over VMC to " + vmc_->address() : vmc.error().message);
  }
  if (!options_.pool) {
    own_pool_ = std::make_unique<ReconstructionPool>(1);
    options_.pool = own_pool_.get();
  }
}

Session::~Session() {
  relayed_.reset();  // nothing relayed is delivered after this
  Close();
  {
    // What is queued still runs: a take that ended is written.
    std::unique_lock lock(mutex_);
    wake_.wait(lock, [&] { return queue_.empty(); });
  }
  options_.pool->Forget(this);
}

wire::Welcome Session::AttachCapture(std::shared_ptr<FramedSocket> socket, uint64_t run_id,
                                     const std::string& credential, SiteMask worn) {
  ReadAfresh();           // a link it replaces may have been paused
  room_->StopRelaying();  // the session is shown from here now
  wire::Welcome welcome = intake_->AttachCapture(std::move(socket), run_id, credential, worn);
  FollowRelay();
  return welcome;
}

void Session::DetachCapture(FramedSocket* socket) {
  if (intake_->DetachCapture(socket)) ReadAfresh();
}

void Session::ReadAfresh() {
  // The next link starts unpaused: its reads are throttled afresh.
  std::lock_guard lock(mutex_);
  intake_paused_ = false;
}

void Session::Close() {
  if (!intake_->Close()) return;
  // Wait for the pool to write the take (shutdown must not lose it).
  std::unique_lock lock(mutex_);
  wake_.wait(lock, [&] { return queue_.empty(); });
}

void Session::StartTake(TakeStart start) {
  Item item;
  item.kind = Item::kStart;
  item.start = std::move(start);
  Enqueue(std::move(item));
}

void Session::PushFrame(const MergedFrame& frame, bool live) {
  Item item;
  item.frame = frame;
  item.live = live;
  Enqueue(std::move(item));
}

void Session::EndTake(int64_t samples, std::function<void()> written) {
  Item item;
  item.kind = Item::kEnd;
  item.samples = samples;
  item.written = std::move(written);
  Enqueue(std::move(item));
}

void Session::Enqueue(Item item) {
  bool pause = false;
  {
    std::lock_guard lock(mutex_);
    queue_.push_back(std::move(item));
    counters_.peak_queue = std::max(counters_.peak_queue, queue_.size());
    if (queue_.size() > options_.max_queued_frames && !intake_paused_)
      pause = intake_paused_ = true;
  }
  if (pause) intake_->PauseReading();
  options_.pool->Schedule(this);
}

bool Session::HasWork() const {
  std::lock_guard lock(mutex_);
  return !queue_.empty();
}

void Session::RunOne() {
  // A turn takes what a batch brings (about 10 frames at 100 Hz), not a
  // burst: so a batch's pose is not held back behind every other session's
  // frames, and a burst waits its turns.
  constexpr int kFramesPerTurn = 16;
  for (int n = 0; n < kFramesPerTurn; ++n) {
    Item item;
    {
      std::lock_guard lock(mutex_);
      if (queue_.empty()) return;
      item = std::move(queue_.front());
    }
    Process(item);
    bool resume = false;
    {
      std::lock_guard lock(mutex_);
      queue_.pop_front();
      if (intake_paused_ && queue_.size() <= options_.max_queued_frames / 2) {
        resume = true;
        intake_paused_ = false;
      }
    }
    if (resume) {
      // Unless the io thread paused the link again meanwhile: a stale resume
      // would leave it read with the flag saying paused, and never paused again.
      asio::post(io_, [this] {
        bool paused;
        {
          std::lock_guard lock(mutex_);
          paused = intake_paused_;
        }
        if (!paused) intake_->ResumeReading();
      });
    }
    wake_.notify_all();
  }
}

void Session::Process(const Item& item) {
  switch (item.kind) {
    case Item::kStart:
      return pipeline_->Start(item.start);
    case Item::kFrame:
      return pipeline_->Push(item.frame, item.live);
    case Item::kEnd:
      pipeline_->End(item.samples);
      asio::post(io_, item.written);
      return;
  }
}

void Session::OnPose(std::shared_ptr<wire::Envelope> pose, int64_t received_us) {
  asio::post(io_, [this, pose = std::move(pose), received_us] {
    const double start = SteadySeconds();
    pose->mutable_pose()->set_server_time_us(WallClockMicros());
    room_->Broadcast(*pose, true);
    if (vmc_) {
      if (Status s = vmc_->Send(skeleton_info_, pose->pose()); !s) {
        log_(s.error().message);
      }
    }
    const double end = SteadySeconds();
    std::lock_guard lock(mutex_);
    counters_.stages.broadcast += end - start;
    // Poses flushed at the end of a take complete no received frame.
    if (received_us) counters_.pose_latency.Add(end - received_us * 1e-6);
  });
  std::lock_guard lock(mutex_);
  ++counters_.poses;
}

void Session::OnAlert(const AlertEvent& event) {
  asio::post(io_, [this, event] { Raise(event); });
}

void Session::OnSegment(int64_t recording_id, const ActivitySegment& segment, int64_t start_us) {
  if (options_.history && recording_id) {
    if (Status s = options_.history->AddSegment(recording_id, segment, start_us); !s) {
      log_(s.error().message);
    }
  }
  asio::post(io_, [this, segment, start_us] {
    room_->RememberSegment(segment);
    if (Today(start_us)) today_activity_[segment.label] += segment.end - segment.start;
  });
}

void Session::OnPosture(int64_t recording_id, const PostureSegment& posture, int64_t start_us) {
  if (options_.history && recording_id) {
    if (Status s = options_.history->AddPosture(recording_id, posture, start_us); !s) {
      log_(s.error().message);
    }
  }
  asio::post(io_, [this, posture, start_us] {
    if (Today(start_us)) {
      today_posture_[std::string(PostureName(posture.posture))] += posture.end - posture.start;
    }
  });
}

bool Session::Today(int64_t us) {
  constexpr int64_t kDayUs = int64_t{86400} * 1'000'000;
  const int64_t now = WallClockMicros();
  if (now >= today_start_us_ + kDayUs || now < today_start_us_) {
    // A new day: what the history holds of it (nothing, unless the server
    // started today; later the day's rows come here as they are written).
    const bool first = today_start_us_ == 0;
    today_start_us_ = now - now % kDayUs;
    today_activity_.clear();
    today_posture_.clear();
    if (first && options_.history) {
      Result<std::vector<DailySummary>> day =
          options_.history->Days(id_, today_start_us_, today_start_us_ + kDayUs);
      if (!day) log_(day.error().message);
      if (day && !day->empty()) {
        today_activity_ = day->front().activity.seconds;
        today_posture_ = day->front().posture_seconds;
      }
    }
  }
  return us >= today_start_us_ && us < today_start_us_ + kDayUs;
}

void Session::OnProgress(const TakeProgress& p) {
  std::lock_guard lock(mutex_);
  ++counters_.frames;
  counters_.stages.reconstruction += p.reconstruction_seconds;
  counters_.stages.surveillance += p.surveillance_seconds;
  counters_.worst_lag_s = std::max(counters_.worst_lag_s, p.lag_seconds);
  lag_s_ = p.lag_seconds;
  if (p.activity) {
    current_activity_.set_label(p.activity->label);
    current_activity_.set_start(p.activity->start);
    current_activity_.set_end(p.time);
  }
  posture_ = p.posture;
  posture_seconds_ = p.posture_seconds;
}

void Session::OnTakeEnded(int64_t recording_id, bool written, int64_t samples, int64_t poses) {
  if (written && options_.history && recording_id) {
    if (Status h = options_.history->EndRecording(recording_id, WallClockMicros(), samples, poses);
        !h) {
      log_(h.error().message);
    }
  }
  std::lock_guard lock(mutex_);
  // The next take shows its own (these are counted in today's, closed).
  lag_s_ = 0;
  current_activity_.Clear();
  posture_ = {};
  posture_seconds_ = {};
}

void Session::AddViewer(std::shared_ptr<FramedSocket> socket, bool may_acknowledge) {
  wire::Envelope status = MakeStatus();
  room_->Add(std::move(socket), may_acknowledge, &status);
  FollowRelay();
}

void Session::RemoveViewer(FramedSocket* socket) {
  room_->Remove(socket);
  // Nobody to answer, and a later viewer may be given its address.
  std::erase_if(sent_acks_, [&](const SentAck& a) { return a.from == socket; });
}

wire::Envelope Session::MakeStatus() {
  wire::Envelope e;
  wire::SessionStatus* s = e.mutable_status();
  intake_->DescribeCapture(s);
  s->set_pose_rate(pose_rate_);
  {
    std::lock_guard lock(mutex_);
    if (intake_->in_take()) {
      *s->mutable_current_activity() = current_activity_;
      if (posture_.posture != Posture::kUnknown) {
        s->set_posture(std::string(PostureName(posture_.posture)));
        s->set_posture_since(posture_.start);
      }
      for (Posture p : {Posture::kUpright, Posture::kSitting, Posture::kLying}) {
        const double seconds = posture_seconds_[static_cast<int>(p)];
        if (seconds > 0) (*s->mutable_posture_seconds())[std::string(PostureName(p))] = seconds;
      }
    }
    Today(WallClockMicros());  // a new day starts from nothing
    auto& activity = *s->mutable_today_activity_seconds();
    for (const auto& [label, seconds] : today_activity_) activity[label] = seconds;
    auto& posture = *s->mutable_today_posture_seconds();
    for (const auto& [name, seconds] : today_posture_) posture[name] = seconds;
    // The ones in progress count too.
    if (intake_->in_take() && !current_activity_.label().empty()) {
      activity[current_activity_.label()] += current_activity_.end() - current_activity_.start();
    }
    if (intake_->in_take() && posture_.posture != Posture::kUnknown) {
      posture[std::string(PostureName(posture_.posture))] += posture_.end - posture_.start;
    }
    s->set_reconstruction_lag(lag_s_);
    SessionCounters c = counters_;
    intake_->AddCounters(&c);
    c.stages.ForEach(
        [&](const char* name, double seconds) { (*s->mutable_stage_seconds())[name] = seconds; });
    s->set_pose_latency_p50_ms(counters_.pose_latency.Percentile(0.5) * 1e3);
    s->set_pose_latency_p99_ms(counters_.pose_latency.Percentile(0.99) * 1e3);
  }
  return e;
}

void Session::SendStatus(FramedSocket* only) {
  const double start = SteadySeconds();
  wire::Envelope status = MakeStatus();
  room_->SendStatus(&status, only);
  const double end = SteadySeconds();
  std::lock_guard lock(mutex_);
  counters_.stages.status += end - start;
}

Status Session::OnAlertAck(const wire::AlertAck& ack, const std::string& by, FramedSocket* from) {
  // Raised at another server, and stored in its history: acknowledged there,
  // and the change comes back relayed (nobody is shown it before it is stored).
  if (std::optional<ViewerRoom::AlertOrigin> origin = room_->RelayedAlert(ack.id());
      origin && options_.relay) {
    const std::string what = "alert " + std::to_string(ack.id()) + " not " +
                             (ack.close() ? "closed" : "acknowledged") + ": ";
    // Sent again: waits once.
    std::erase_if(sent_acks_, [&](const SentAck& a) {
      return a.from == from && a.server == origin->server && a.id == origin->id;
    });
    const size_t mine = static_cast<size_t>(std::count_if(
        sent_acks_.begin(), sent_acks_.end(), [&](const SentAck& a) { return a.from == from; }));
    if (mine >= kSentAcksPerViewer || sent_acks_.size() >= kSentAcks) {
      return Error{what + "too many acknowledgements wait for an answer from other servers"};
    }
    // Without the relay followed, the change would never be seen here.
    if (!relayed_) return Error{what + "this server does not hear from " + LogText(origin->server)};
    wire::AlertAck there = ack;
    there.set_id(origin->id);
    if (Status s = options_.relay->Acknowledge(id_, origin->server, there, by); !s) {
      return Error{what + s.error().message};
    }
    sent_acks_.push_back({origin->server, origin->id, ack.id(), ack.close(), from,
                          SteadySeconds() + kAckAnswerSeconds});
    return {};
  }
  return room_->Acknowledge(ack, by);
}

void Session::AnswerLateAcks() {
  const double now = SteadySeconds();
  for (auto it = sent_acks_.begin(); it != sent_acks_.end();) {
    if (it->deadline > now) {
      ++it;
      continue;
    }
    wire::Envelope e;
    e.mutable_error()->set_code(wire::ERROR_STORAGE);
    e.mutable_error()->set_message(
        "alert " + std::to_string(it->shown_id) + " not " +
        (it->close ? "closed" : "acknowledged") + ": server " + LogText(it->server) +
        ", which raised it, did not confirm in " +
        std::to_string(static_cast<int>(kAckAnswerSeconds)) +
        " s; nothing changed here (acknowledge it again, or at that server)");
    room_->Tell(it->from, e);
    log_("an acknowledgement of alert " + std::to_string(it->id) + " of " + LogText(it->server) +
         " got no answer");
    it = sent_acks_.erase(it);
  }
}

void Session::FollowRelay() {
  if (!options_.relay) return;
  // With a take open, acknowledgements of its alerts may come from elsewhere.
  if (room_->size() == 0 && !intake_->capture_connected() && !intake_->in_take()) {
    relayed_.reset();
    room_->ForgetRelayed();  // not kept up to date from now on
    return;
  }
  if (relayed_) return;
  Result<std::unique_ptr<SessionRelay::Feed>> feed = options_.relay->Follow(
      id_, [this, inbox = relay_inbox_, alive = std::weak_ptr<char>(alive_)](Relayed r) {
        if (!inbox->Push(std::move(r))) return;
        asio::post(io_, [this, inbox, alive] {
          if (!alive.lock()) return;
          for (Relayed& taken : inbox->Take()) OnRelayed(std::move(taken));
        });
      });
  if (!feed) {
    if (!follow_failed_) log_(feed.error().message + " (tried again every second)");
    follow_failed_ = true;
    return;
  }
  follow_failed_ = false;
  relayed_ = std::move(*feed);
}

void Session::OnRelayed(Relayed r) {
  if (!r.by.empty()) {
    // Made at another server's viewer, of an alert raised here (its id here).
    if (Status s = room_->Acknowledge(r.message.alert_ack(), r.by); !s) log_(s.error().message);
    return;
  }
  // With the capture node here, this server's viewers see its own; only
  // changes to alerts shown before come through (acknowledged elsewhere).
  const bool change = r.message.has_alert() && r.message.alert().state() != wire::ALERT_OPEN;
  if (change) {
    // The answer to acknowledgements sent from here (or made elsewhere).
    std::erase_if(sent_acks_, [&](const SentAck& a) {
      return a.server == r.from && a.id == r.message.alert().id();
    });
  }
  if (intake_->capture_connected() && !change) return;
  // Only the server with the capture node relays its status.
  if (r.message.has_status() && r.message.status().capture_connected()) intake_->MovedTo(r.from);
  room_->ShowRelayed(r.message, r.from);
}

void Session::Tick() {
  double lag;
  {
    std::lock_guard lock(mutex_);
    pose_rate_ = static_cast<double>(counters_.poses - poses_at_last_tick_);
    poses_at_last_tick_ = counters_.poses;
    lag = lag_s_;
  }
  intake_->Tick();
  // While a resumed take is rebuilt the node's samples wait unread: no lag of
  // theirs says so yet, and one alert is enough when they come.
  lag = std::max(lag, intake_->RebuildingFor());
  FollowRelay();
  AnswerLateAcks();
  if (lag > options_.lag_alert_seconds && !lag_reported_) {
    lag_reported_ = true;
    Raise({"reconstruction_behind",
           AlertSeverity::kWarning,
           intake_->newest_seconds(),
           "the reconstruction is " + std::to_string(lag).substr(0, 4) + " s behind real time",
           {}});
  } else if (lag < options_.lag_alert_seconds / 2) {
    lag_reported_ = false;
  }
  SendStatus(nullptr);
}

SessionCounters Session::counters() const {
  std::lock_guard lock(mutex_);
  SessionCounters c = counters_;
  intake_->AddCounters(&c);
  c.dropped_poses = room_->dropped() + relay_inbox_->dropped_poses();
  return c;
}

}  // namespace posewatch
