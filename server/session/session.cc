#include "server/session/session.h"

#include <cstdlib>
#include <ctime>

#include "common/util/file_io.h"

namespace posewatch {
namespace {

std::string UtcStamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

std::string SiteList(const SiteMask& m) {
  std::string s;
  for (int i = 0; i < kSensorSiteCount; ++i) {
    if (!m[i]) continue;
    if (!s.empty()) s += ", ";
    s += SiteName(static_cast<SensorSite>(i));
  }
  return s;
}

}  // namespace

Session::Session(asio::io_context& io, std::string id, const MotionDatabase& db,
                 SessionOptions options, Logger log)
    : io_(io), id_(std::move(id)), db_(db), options_(std::move(options)), log_(std::move(log)) {
  SkeletonInfo info;
  info.skeleton = db.skeleton;
  info.metres_per_unit = db.mapping.metres_per_unit;
  info.frame_rate = db.params.rate;
  Result<std::unique_ptr<Reconstructor>> probe = Reconstructor::Create(db, options_.reconstructor);
  if (probe) {
    info.action_labels = (*probe)->labels();
    info.filter_latency_frames = (*probe)->LatencyFrames();
  }
  info.name = db.mapping.name;
  DescribeSkeleton(info, skeleton_.mutable_skeleton());
  worker_ = std::thread([this] { Work(); });
}

Session::~Session() {
  Close();
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  worker_.join();
}

wire::Ack Session::Positions() const {
  wire::Ack ack;
  for (int s = 0; s < kSensorSiteCount; ++s) {
    if (received_[s] == 0) continue;
    wire::StreamPosition* p = ack.add_received();
    p->set_site(s);
    p->set_sequence(received_[s]);
  }
  return ack;
}

wire::Welcome Session::AttachCapture(std::shared_ptr<FramedSocket> socket, uint64_t run_id) {
  if (capture_ && capture_.get() != socket.get()) capture_->Close("replaced by a new link");
  capture_ = std::move(socket);
  capture_gone_us_ = 0;
  if (offline_reported_) Alert("capture_online", wire::SEVERITY_INFO, "the capture node is back");
  offline_reported_ = false;
  if (run_id != run_id_) {
    // Another run of the node: the take in progress is over.
    if (merger_) Close();
    run_id_ = run_id;
    received_.fill(0);
    Resume();
  }
  wire::Welcome w;
  w.set_protocol_version(kProtocolVersion);
  w.set_session_id(id_);
  w.set_server_name("posewatch-server");
  *w.mutable_received() = Positions().received();
  SendStatus(nullptr);
  return w;
}

void Session::DetachCapture(FramedSocket* socket) {
  if (capture_.get() != socket) return;
  capture_.reset();
  capture_gone_us_ = WallClockMicros();
  SendStatus(nullptr);
}

void Session::Resume() {
  // The newest recording of this session, if it belongs to this run.
  std::error_code ec;
  std::filesystem::path newest;
  for (const auto& e : std::filesystem::directory_iterator(options_.data_dir / id_, ec)) {
    if (e.is_directory() && e.path().filename() > newest.filename()) newest = e.path();
  }
  if (newest.empty()) return;
  Result<std::string> run = ReadFile(newest / "run");
  if (!run || std::strtoull(run->c_str(), nullptr, 10) != run_id_) return;
  Result<SampleLog> log = ReadSampleLog(newest / "capture.pwlog");
  if (!log) {
    log_("session " + id_ + ": cannot resume from " + newest.string() + ": " + log.error().message);
    return;
  }
  for (const wire::SampleBatch& b : log->batches) {
    for (const wire::SensorSample& s : b.samples()) {
      received_[s.site()] = std::max(received_[s.site()], s.sequence());
    }
  }
  if (std::filesystem::exists(newest / "poses.bvh", ec)) return;  // that take was complete
  // The take was cut short (the server stopped): carry on recording it, and
  // rebuild the reconstruction from what it holds, for the BVH only.
  StartTake(newest);
  for (const wire::SampleBatch& b : log->batches) {
    for (const wire::SensorSample& s : b.samples()) {
      merger_->Add(static_cast<int>(s.site()), s.host_time_us(), ReadingFromWire(s),
                   b.sent_time_us());
    }
  }
  merger_->Drain([this](const MergedFrame& f) { EnqueueFrame(f, /*broadcast=*/false); });
  log_("session " + id_ + ": resumed the take in " + newest.string() + " (" +
       std::to_string(log->batches.size()) + " batches" +
       (log->torn_tail ? ", torn tail dropped" : "") + ")");
}

void Session::StartTake(std::filesystem::path dir) {
  const bool resumed = !dir.empty();
  take_dir_ = resumed
                  ? std::move(dir)
                  : options_.data_dir / id_ / (UtcStamp() + "-" + std::to_string(run_id_ % 100000));
  std::error_code ec;
  std::filesystem::create_directories(take_dir_, ec);
  Status s = resumed ? Status() : WriteFileAtomically(take_dir_ / "run", std::to_string(run_id_));
  if (s) s = capture_log_.Open(take_dir_ / "capture.pwlog", false);
  if (!s) log_("session " + id_ + ": " + s.error().message + " (the take is not recorded)");
  merger_ = std::make_unique<StreamMerger>(options_.merger);
  reported_missing_.reset();
  take_ended_ = false;
  Item start;
  start.kind = Item::kStart;
  start.take_dir = take_dir_;
  Enqueue(std::move(start));
  log_("session " + id_ + ": take started, recording in " + take_dir_.string());
}

void Session::OnSamples(FramedSocket* from, const wire::SampleBatch& batch) {
  if (from != capture_.get()) return;
  wire::SampleBatch fresh;
  uint64_t duplicates = 0, gaps = 0;
  for (const wire::SensorSample& s : batch.samples()) {
    if (Status v = ValidateSample(s); !v) {
      wire::Envelope e;
      e.mutable_error()->set_code(wire::ERROR_MALFORMED);
      e.mutable_error()->set_message(v.error().message);
      capture_->CloseWith(&e, "invalid sample: " + v.error().message);
      return;
    }
    uint64_t& last = received_[s.site()];
    if (s.sequence() <= last) {
      ++duplicates;  // resent after a reconnect: already here
      continue;
    }
    if (s.sequence() != last + 1) ++gaps;
    last = s.sequence();
    *fresh.add_samples() = s;
  }
  if (fresh.samples_size() > 0) {
    if (!merger_) StartTake({});
    fresh.set_sent_time_us(batch.sent_time_us());
    if (capture_log_.is_open()) {
      if (Status s = capture_log_.Append(fresh); !s) {
        Alert("recording_failed", wire::SEVERITY_CRITICAL, s.error().message);
        capture_log_.Close();
      }
    }
    for (const wire::SensorSample& s : fresh.samples()) {
      merger_->Add(static_cast<int>(s.site()), s.host_time_us(), ReadingFromWire(s),
                   batch.sent_time_us());
    }
    merger_->Drain([this](const MergedFrame& f) { EnqueueFrame(f); });
  }
  {
    std::lock_guard lock(mutex_);
    counters_.samples += fresh.samples_size();
    counters_.duplicates += duplicates;
    counters_.gaps += gaps;
  }
  wire::Envelope ack;
  *ack.mutable_ack() = Positions();
  if (batch.end_of_take()) {
    // Acknowledged once the last poses are out, so a node that exits on
    // this acknowledgement leaves complete recordings behind.
    ack.mutable_ack()->set_end_of_take(true);
    if (merger_) {
      EndTake(capture_, ack.ack());
      return;
    }
  }
  capture_->Send(ack);
}

void Session::EndTake(std::weak_ptr<FramedSocket> ack_to, const wire::Ack& ack) {
  merger_->Flush([this](const MergedFrame& f) { EnqueueFrame(f); });
  Item end;
  end.kind = Item::kEnd;
  end.ack_to = std::move(ack_to);
  end.ack = ack;
  Enqueue(std::move(end));
  if (Status s = capture_log_.Sync(); !s) log_(s.error().message);
  capture_log_.Close();
  merger_.reset();
}

void Session::Close() {
  if (!merger_) return;
  EndTake({}, {});
  // Wait for the worker to write the take (shutdown must not lose it).
  std::unique_lock lock(mutex_);
  wake_.wait(lock, [&] { return queue_.empty() || stopping_; });
}

void Session::EnqueueFrame(const MergedFrame& frame, bool broadcast) {
  Item item;
  item.frame = frame;
  item.broadcast = broadcast;
  Enqueue(std::move(item));
}

void Session::Enqueue(Item item) {
  {
    std::lock_guard lock(mutex_);
    queue_.push_back(std::move(item));
  }
  wake_.notify_all();
}

void Session::Work() {
  std::unique_ptr<Reconstructor> rec;
  std::unique_ptr<PoseRecording> recording;
  std::filesystem::path bvh_path;
  PoseFrame pose;
  uint64_t sequence = 0;
  std::vector<glm::dquat> rotations;
  glm::dvec3 root;

  auto emit = [&](const PoseFrame& p, int64_t sent_us, bool broadcast) {
    auto env = std::make_shared<wire::Envelope>();
    wire::PoseFrame* w = env->mutable_pose();
    w->set_sequence(++sequence);
    w->set_time(p.time);
    PoseToWire(p.root_position, p.rotations, w);
    w->set_action(static_cast<uint32_t>(p.label));
    w->set_confidence(p.confidence);
    w->set_missing_sites(p.missing_sites);
    w->set_source_sent_time_us(sent_us);
    // Recorded as the viewers receive it (through the wire's floats).
    PoseFromWire(*w, &root, &rotations);
    recording->Append(root, rotations);
    if (!broadcast) return;
    asio::post(io_, [this, env] {
      env->mutable_pose()->set_server_time_us(WallClockMicros());
      Broadcast(*env, true);
    });
    std::lock_guard lock(mutex_);
    ++counters_.poses;
  };

  for (;;) {
    Item item;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;
      item = std::move(queue_.front());
    }
    if (item.kind == Item::kStart) {
      // Made before the first frame arrives, so it does not delay that frame.
      bvh_path = item.take_dir / "poses.bvh";
      Result<std::unique_ptr<Reconstructor>> r = Reconstructor::Create(db_, options_.reconstructor);
      if (!r) {
        log_("session " + id_ + ": " + r.error().message);
      } else {
        rec = std::move(*r);
        pose = rec->MakePose();
        recording = std::make_unique<PoseRecording>(db_.skeleton, db_.mapping.metres_per_unit,
                                                    1.0 / db_.params.rate);
      }
    } else if (item.kind == Item::kFrame) {
      if (rec) {
        const int64_t sent = item.frame.sent_time_us;
        rec->PushSample(item.frame.input,
                        [&](const PoseFrame& p) { emit(p, sent, item.broadcast); });
        const double lag = (WallClockMicros() - sent) * 1e-6;
        std::lock_guard lock(mutex_);
        ++counters_.frames;
        counters_.worst_lag_s = std::max(counters_.worst_lag_s, lag);
      }
    } else {
      if (rec) {
        while (rec->Flush(&pose)) emit(pose, item.frame.sent_time_us, true);
        if (Status s = recording->Write(bvh_path); !s) {
          log_("session " + id_ + ": " + s.error().message);
        } else {
          log_("session " + id_ + ": take recorded, " + std::to_string(recording->frames()) +
               " poses in " + bvh_path.string());
        }
      }
      rec.reset();
      recording.reset();
      asio::post(io_, [this, to = item.ack_to, ack = item.ack] {
        take_ended_ = !merger_;  // unless another take has begun meanwhile
        SendStatus(nullptr);
        if (auto s = to.lock()) {
          wire::Envelope e;
          *e.mutable_ack() = ack;
          s->Send(e);
        }
      });
    }
    {
      std::lock_guard lock(mutex_);
      queue_.pop_front();
    }
    wake_.notify_all();
  }
}

void Session::Broadcast(const wire::Envelope& message, bool droppable) {
  auto frame = std::make_shared<std::string>();
  if (Status s = AppendFrame(message, frame.get()); !s) return;
  uint64_t dropped = 0;
  for (const auto& v : viewers_) {
    const uint64_t before = v->dropped();
    v->SendEncoded(frame, droppable);
    dropped += v->dropped() - before;
  }
  if (dropped) {
    std::lock_guard lock(mutex_);
    counters_.dropped_poses += dropped;
  }
}

void Session::AddViewer(std::shared_ptr<FramedSocket> socket) {
  wire::Envelope welcome;
  welcome.mutable_welcome()->set_protocol_version(kProtocolVersion);
  welcome.mutable_welcome()->set_session_id(id_);
  welcome.mutable_welcome()->set_server_name("posewatch-server");
  socket->Send(welcome);
  socket->Send(skeleton_);
  for (const wire::Envelope& a : alerts_) socket->Send(a);
  viewers_.insert(socket);
  SendStatus(socket.get());
}

void Session::RemoveViewer(FramedSocket* socket) {
  for (auto it = viewers_.begin(); it != viewers_.end(); ++it) {
    if (it->get() == socket) {
      viewers_.erase(it);
      return;
    }
  }
}

void Session::SendStatus(FramedSocket* only) {
  wire::Envelope e;
  wire::SessionStatus* s = e.mutable_status();
  s->set_capture_connected(capture_ != nullptr);
  if (merger_) {
    const SiteMask live = merger_->live();
    s->set_present_sites(static_cast<uint32_t>(live.to_ulong()));
    s->set_missing_sites(static_cast<uint32_t>((merger_->seen() & ~live).to_ulong()));
  }
  s->set_take_ended(take_ended_);
  s->set_pose_rate(pose_rate_);
  s->set_viewers(static_cast<int>(viewers_.size()));
  if (only) {
    only->Send(e);
  } else {
    Broadcast(e, false);
  }
}

void Session::Alert(const std::string& kind, wire::Severity severity, const std::string& message) {
  wire::Envelope e;
  wire::Alert* a = e.mutable_alert();
  a->set_id(next_alert_++);
  a->set_kind(kind);
  a->set_severity(severity);
  a->set_time(merger_ ? merger_->newest_seconds() : 0);
  a->set_message(message);
  log_("session " + id_ + ": alert " + kind + ": " + message);
  alerts_.push_back(e);
  if (alerts_.size() > 100) alerts_.erase(alerts_.begin());
  Broadcast(e, false);
}

void Session::Tick() {
  {
    std::lock_guard lock(mutex_);
    pose_rate_ = static_cast<double>(counters_.poses - poses_at_last_tick_);
    poses_at_last_tick_ = counters_.poses;
  }
  if (merger_) {
    const SiteMask missing = merger_->seen() & ~merger_->live();
    if (const SiteMask lost = missing & ~reported_missing_; lost.any()) {
      Alert("remote_lost", wire::SEVERITY_WARNING,
            "no data from the " + SiteList(lost) + " remote; reconstructing without it");
    }
    if (const SiteMask back = reported_missing_ & ~missing; back.any()) {
      Alert("remote_back", wire::SEVERITY_INFO, "the " + SiteList(back) + " remote is back");
    }
    reported_missing_ = missing;
  }
  if (capture_gone_us_ && !offline_reported_ && !take_ended_ &&
      (WallClockMicros() - capture_gone_us_) * 1e-6 > options_.offline_alert_seconds) {
    Alert("capture_offline", wire::SEVERITY_WARNING,
          "no data from the capture node for " +
              std::to_string(static_cast<int>(options_.offline_alert_seconds)) + " s");
    offline_reported_ = true;
  }
  SendStatus(nullptr);
}

SessionCounters Session::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

}  // namespace posewatch
