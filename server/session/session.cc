#include "server/session/session.h"

#include <cstdlib>
#include <ctime>

#include "common/util/file_io.h"
#include "common/util/steady_seconds.h"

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

Session::Session(asio::io_context& io, std::string id, DatabaseSets& dbs, SessionOptions options,
                 Logger log)
    : io_(io),
      id_(std::move(id)),
      dbs_(dbs),
      db_(dbs.default_db()),
      options_(std::move(options)),
      log_(std::move(log)),
      intake_(options_.intake),
      durable_(options_.intake),
      sync_timer_(io) {
  SkeletonInfo& info = skeleton_info_;
  info.skeleton = db_.skeleton;
  info.metres_per_unit = db_.mapping.metres_per_unit;
  info.frame_rate = db_.params.rate;
  Result<std::unique_ptr<Reconstructor>> probe = Reconstructor::Create(db_, options_.reconstructor);
  if (probe) {
    info.action_labels = (*probe)->labels();
    info.filter_latency_frames = (*probe)->LatencyFrames();
  }
  info.name = db_.mapping.name;
  info.humanoid = db_.joints.humanoid;
  wire::Envelope skeleton;
  DescribeSkeleton(info, skeleton.mutable_skeleton());
  const Logger prefixed = [this](const std::string& line) { log_("session " + id_ + ": " + line); };
  room_ = std::make_unique<ViewerRoom>(id_, std::move(skeleton), options_.history, prefixed);
  TakePipelineOptions take;
  take.reconstructor = options_.reconstructor;
  take.alert_rules = options_.alert_rules;
  take.min_segment_seconds = options_.min_segment_seconds;
  take.labels = info.action_labels;
  pipeline_ = std::make_unique<TakePipeline>(dbs_, std::move(take), static_cast<TakeOutput&>(*this),
                                             prefixed);
  if (!options_.vmc.empty()) {
    // A numeric address (resolved by the server at start): no lookup here.
    Result<std::unique_ptr<VmcSender>> vmc = VmcSender::Open(options_.vmc);
    if (vmc) vmc_ = std::move(*vmc);
    log_("session " + id_ + ": " +
         (vmc ? "poses also go over VMC to " + vmc_->address() : vmc.error().message));
  }
  if (!options_.pool) {
    own_pool_ = std::make_unique<ReconstructionPool>(1);
    options_.pool = own_pool_.get();
  }
}

Session::~Session() {
  Close();
  {
    // What is queued still runs: a take that ended is written.
    std::unique_lock lock(mutex_);
    wake_.wait(lock, [&] { return queue_.empty(); });
  }
  options_.pool->Forget(this);
}

wire::Ack Session::Positions() const {
  wire::Ack ack;
  for (int s = 0; s < kSensorSiteCount; ++s) {
    if (durable_.sequence(s) == 0) continue;
    wire::StreamPosition* p = ack.add_received();
    p->set_site(s);
    p->set_sequence(durable_.sequence(s));
  }
  return ack;
}

bool Session::CaptureBusy(const std::string& credential) const {
  return capture_ && capture_->open() && credential != capture_credential_;
}

wire::Welcome Session::AttachCapture(std::shared_ptr<FramedSocket> socket, uint64_t run_id,
                                     const std::string& credential, SiteMask worn) {
  if (capture_ && capture_.get() != socket.get()) {
    decoded_before_ += capture_->decode_seconds();  // its DetachCapture will not count it
    capture_->Close("replaced by a new link");
  }
  capture_ = std::move(socket);
  capture_credential_ = credential;
  capture_heard_s_ = SteadySeconds();
  if (offline_reported_) Raise("capture_online", AlertSeverity::kInfo, "the capture node is back");
  offline_reported_ = false;
  // A node from before Hello.sites says nothing: any site is taken from it,
  // and it is reconstructed as the default set.
  const SiteMask admitted = worn.any() ? worn : SiteMask().set();
  if (worn.none()) {
    for (SensorSite site : db_.layout.sensors.sites) worn.set(static_cast<int>(site));
  }
  if (run_id != run_id_) {
    // Another run of the node: the take in progress is over (written by the
    // worker in its turn; the io thread does not wait for it).
    if (merger_) EndTake({}, {});
    run_id_ = run_id;
    worn_ = worn;
    intake_ = durable_ = SampleIntake(options_.intake, admitted);
    stored_.Clear();
    conflict_reported_ = false;
    Resume();
  } else if (worn != worn_) {
    // The same run with other remotes: a take of the new set.
    if (merger_) EndTake({}, {});
    worn_ = worn;
    intake_.Wear(admitted);
    durable_.Wear(admitted);
  }
  // The welcome says what is stored, so what was written since the last sync is synced first.
  if (Status s = Sync(); !s) StorageFailed(s.error());
  wire::Welcome w;
  w.set_protocol_version(kProtocolVersion);
  w.set_session_id(id_);
  w.set_server_name("posewatch-server");
  *w.mutable_received() = Positions().received();
  SendStatus(nullptr);
  return w;
}

void Session::HeardFromCapture(FramedSocket* from) {
  if (capture_.get() == from) capture_heard_s_ = SteadySeconds();
}

void Session::DetachCapture(FramedSocket* socket) {
  if (capture_.get() != socket) return;
  decoded_before_ += socket->decode_seconds();
  capture_.reset();
  {
    // A new link starts unpaused: its reads are throttled afresh.
    std::lock_guard lock(mutex_);
    intake_paused_ = false;
  }
  SendStatus(nullptr);
}

void Session::Resume() {
  // Every recording of this run holds samples that were acknowledged (a run
  // is split into takes by server restarts): all of them set the positions,
  // so none is asked for again. The newest folder, if it is this run's and
  // unfinished, is carried on.
  std::error_code ec;
  std::vector<std::filesystem::path> takes;
  std::filesystem::path newest;
  for (const auto& e : std::filesystem::directory_iterator(options_.data_dir / id_, ec)) {
    if (!e.is_directory()) continue;
    if (e.path().filename() > newest.filename()) newest = e.path();
    Result<std::string> run = ReadFile(e.path() / "run");
    if (run && std::strtoull(run->c_str(), nullptr, 10) == run_id_) takes.push_back(e.path());
  }
  std::sort(takes.begin(), takes.end());
  std::optional<SampleLog> last;
  std::vector<const wire::SensorSample*> valid;  // of the newest take, new to the positions
  uint64_t skipped = 0, skipped_in_newest = 0;
  std::string first_bad;
  for (const std::filesystem::path& take : takes) {
    Result<SampleLog> log = ReadSampleLog(take / "capture.pwlog");
    if (!log) {
      Raise("recording_damaged", AlertSeverity::kWarning,
            "cannot read " + take.string() + " back: " + log.error().message);
      continue;
    }
    // Made durable now, whatever the last server managed: the welcome will say it is held.
    if (Status s = SyncFile(take / "capture.pwlog"); !s) log_(s.error().message);
    const bool carried_on = take == newest;
    if (carried_on) last = std::move(*log);
    for (const wire::SampleBatch& b : carried_on ? last->batches : log->batches) {
      for (const wire::SensorSample& s : b.samples()) {
        if (s.site() >= static_cast<uint32_t>(kSensorSiteCount)) {
          if (skipped++ == 0) first_bad = "site " + std::to_string(s.site()) + " out of range";
          continue;
        }
        const int site = static_cast<int>(s.site());
        const bool fresh = s.sequence() > intake_.sequence(site);
        // Samples that are not valid (written by an older server) keep their
        // place in the sequence but are never replayed, nor set the clock.
        Status v = ValidateSample(s);
        intake_.Restore(site, s.sequence(), v ? s.host_time_us() : -1);
        stored_.Remember(s);
        if (!v) {
          if (skipped++ == 0) first_bad = v.error().message;
          skipped_in_newest += carried_on;
        } else if (fresh && carried_on) {
          valid.push_back(&s);
        }
      }
    }
  }
  durable_ = intake_;
  if (skipped) {
    log_("session " + id_ + ": skipped " + std::to_string(skipped) +
         " invalid samples of the run's capture logs (first: " + first_bad + ")");
  }
  // Alerted for the take carried on only: older takes were reported when they were resumed.
  if (skipped_in_newest) {
    Raise("recording_damaged", AlertSeverity::kWarning,
          std::to_string(skipped_in_newest) +
              " invalid samples in the resumed recording were skipped");
  }
  if (!last || std::filesystem::exists(newest / "poses.bvh", ec)) return;  // nothing to carry on
  if (options_.history) {
    Result<std::optional<RecordingRow>> row = options_.history->FindRecording(newest);
    if (row && *row) {
      recording_id_ = (*row)->id;
      if (Status s = options_.history->ResumeRecording(recording_id_); !s) log_(s.error().message);
    }
  }
  // The take was cut short (the server stopped): carry on recording it, and
  // rebuild the reconstruction from what it holds, for the BVH only.
  StartTake(newest);
  for (const wire::SampleBatch& b : last->batches) take_samples_ += b.samples_size();
  synced_take_samples_ = take_samples_;
  for (const wire::SensorSample* s : valid) {
    merger_->Add(static_cast<int>(s->site()), s->host_time_us(), ReadingFromWire(*s), 0,
                 HealthFromWire(*s));
  }
  merger_->Drain([this](const MergedFrame& f) { EnqueueFrame(f, /*live=*/false); });
  log_("session " + id_ + ": resumed the take in " + newest.string() + " (" +
       std::to_string(last->batches.size()) + " batches" +
       (last->torn_tail ? ", torn tail dropped" : "") + ")");
}

void Session::StartTake(std::filesystem::path dir) {
  const bool resumed = !dir.empty();
  take_dir_ = resumed
                  ? std::move(dir)
                  : options_.data_dir / id_ / (UtcStamp() + "-" + std::to_string(run_id_ % 100000));
  // Two takes of one run in the same second get folders of their own.
  std::error_code exists;
  for (int n = 2; !resumed && std::filesystem::exists(take_dir_, exists); ++n) {
    take_dir_ = take_dir_.parent_path() /
                (take_dir_.filename().string().substr(0, take_dir_.filename().string().rfind('.')) +
                 "." + std::to_string(n));
  }
  if (!resumed && options_.history) {
    // Known to the history before it exists on disk.
    Result<int64_t> row =
        options_.history->BeginRecording(id_, run_id_, take_dir_, WallClockMicros());
    if (!row) log_("session " + id_ + ": " + row.error().message);
    recording_id_ = row ? *row : 0;
  }
  std::error_code ec;
  std::filesystem::create_directories(take_dir_, ec);
  Status s = resumed ? Status() : WriteFileAtomically(take_dir_ / "run", std::to_string(run_id_));
  if (s) s = capture_log_.Open(take_dir_ / "capture.pwlog", false);
  // The new folder and log are entries of their folders: synced too, or a
  // power cut could lose a take whose samples were acknowledged.
  if (s && !resumed) s = SyncFile(take_dir_);
  if (s && !resumed) s = SyncFile(take_dir_.parent_path());
  // Store() tries again with the first batch, and refuses the node until it can.
  if (!s) log_("session " + id_ + ": " + s.error().message);
  merger_ = std::make_unique<StreamMerger>(options_.merger);
  take_samples_ = synced_take_samples_ = 0;
  reported_missing_.reset();
  take_ended_ = false;
  Item start;
  start.kind = Item::kStart;
  start.start.bvh_path = take_dir_ / "poses.bvh";
  start.start.recording_id = recording_id_;
  std::vector<SensorSite> sites;
  for (int site = 0; site < kSensorSiteCount; ++site) {
    if (worn_[site]) sites.push_back(static_cast<SensorSite>(site));
  }
  start.start.worn = SensorSetForSites(std::move(sites));
  Enqueue(std::move(start));
  log_("session " + id_ + ": take started with " + SiteList(worn_) + ", recording in " +
       take_dir_.string());
}

void Session::OnSamples(FramedSocket* from, const wire::SampleBatch& batch) {
  if (from != capture_.get()) return;
  const double arrived = SteadySeconds();
  if (batch.sent_time_us() < 0 || batch.sent_time_us() > kMaxTimestampUs) {
    return RefuseCapture(
        wire::ERROR_MALFORMED,
        "batch: sent_time_us " + std::to_string(batch.sent_time_us()) + " out of range");
  }
  SampleIntake next = intake_;
  fresh_.Clear();
  const Admission admission = next.Admit(batch, stored_, &fresh_);
  const double admitted = SteadySeconds();
  if (!admission) {
    {
      std::lock_guard lock(mutex_);
      counters_.refused += static_cast<uint64_t>(batch.samples_size());
    }
    if (admission.refusal == Admission::Refusal::kInvalid)
      return RefuseCapture(wire::ERROR_MALFORMED, admission.why);
    // Not to be taken for a resend, and the clinic must know (once a run:
    // the impostor could come back again and again).
    if (!conflict_reported_) {
      Raise("capture_conflict", AlertSeverity::kWarning,
            "two devices send under capture credential " + capture_credential_ +
                ": revoke it (posewatch-server credentials revoke) and give the real device a "
                "new one; " +
                admission.why);
    }
    conflict_reported_ = true;
    return RefuseCapture(wire::ERROR_CONFLICT, admission.why);
  }
  double stored = admitted, merged = admitted;
  if (fresh_.samples_size() > 0) {
    if (!merger_) StartTake({});
    fresh_.set_sent_time_us(batch.sent_time_us());
    // Stored before anything else sees it; acknowledged once synced.
    if (Status s = Store(fresh_); !s) return StorageFailed(s.error());
    intake_ = next;
    ScheduleSync();
    stored = SteadySeconds();
    const int64_t received_us = static_cast<int64_t>(arrived * 1e6);
    for (const wire::SensorSample& s : fresh_.samples()) {
      stored_.Remember(s);
      merger_->Add(static_cast<int>(s.site()), s.host_time_us(), ReadingFromWire(s),
                   batch.sent_time_us(), HealthFromWire(s), received_us);
    }
    merger_->Drain([this](const MergedFrame& f) { EnqueueFrame(f); });
    merged = SteadySeconds();
  }
  {
    std::lock_guard lock(mutex_);
    counters_.samples += fresh_.samples_size();
    counters_.duplicates += admission.duplicates;
    ++counters_.batches;
    counters_.stages.decode = decoded_before_ + from->decode_seconds();
    counters_.stages.intake += admitted - arrived;
    counters_.stages.store += stored - admitted;
    counters_.stages.merge += merged - stored;
  }
  if (batch.end_of_take()) {
    if (Status s = Sync(); !s) return StorageFailed(s.error());
    wire::Envelope ack;
    *ack.mutable_ack() = Positions();
    // Acknowledged once the last poses are out, so a node that exits on
    // this acknowledgement leaves complete recordings behind.
    ack.mutable_ack()->set_end_of_take(true);
    if (merger_) {
      EndTake(capture_, ack.ack());
      return;
    }
    capture_->Send(ack);
  } else if (fresh_.samples_size() == 0 && !sync_pending_) {
    SendAck();  // only resends: what they repeat is stored and synced already
  }
}

Status Session::Store(const wire::SampleBatch& fresh) {
  if (!capture_log_.is_open()) {
    // Opening again after a failure appends after the last whole record.
    std::error_code ec;
    std::filesystem::create_directories(take_dir_, ec);
    if (ec) return Error{take_dir_.string() + ": cannot create: " + ec.message()};
    if (Status s = capture_log_.Open(take_dir_ / "capture.pwlog", false); !s) return s;
  }
  if (Status s = capture_log_.Append(fresh); !s) return s;
  take_samples_ += fresh.samples_size();
  if (storage_failed_) {
    storage_failed_ = false;
    Raise("recording_resumed", AlertSeverity::kInfo, "samples are stored again");
  }
  return {};
}

Status Session::Sync() {
  sync_pending_ = false;
  const double start = SteadySeconds();
  Status synced = capture_log_.Sync();
  {
    std::lock_guard lock(mutex_);
    counters_.stages.sync += SteadySeconds() - start;
  }
  if (Status s = synced; !s) {
    // What was written since the last sync may not be on disk: forget it,
    // so the node (which still holds it) sends it again.
    capture_log_.Close();
    intake_ = durable_;
    take_samples_ = synced_take_samples_;
    return s;
  }
  durable_ = intake_;
  synced_take_samples_ = take_samples_;
  return {};
}

void Session::ScheduleSync() {
  if (sync_pending_) return;
  sync_pending_ = true;
  sync_timer_.expires_after(
      std::chrono::microseconds(static_cast<int64_t>(options_.sync_interval_seconds * 1e6)));
  sync_timer_.async_wait([this](std::error_code ec) {
    if (ec || !sync_pending_) return;
    if (Status s = Sync(); !s) return StorageFailed(s.error());
    SendAck();
  });
}

void Session::SendAck() {
  if (!capture_) return;
  wire::Envelope ack;
  *ack.mutable_ack() = Positions();
  capture_->Send(ack);
}

void Session::StorageFailed(const Error& error) {
  if (!storage_failed_) {
    storage_failed_ = true;
    Raise("recording_failed", AlertSeverity::kCritical,
          "samples cannot be stored (" + error.message +
              "); the capture node keeps them until the server can store them again");
  }
  log_("session " + id_ + ": " + error.message);
  RefuseCapture(wire::ERROR_STORAGE, "the server cannot store samples: " + error.message);
}

void Session::RefuseCapture(wire::ErrorCode code, const std::string& why) {
  if (!capture_) return;
  wire::Envelope e;
  e.mutable_error()->set_code(code);
  e.mutable_error()->set_message(why);
  capture_->CloseWith(&e, why);
}

void Session::EndTake(std::weak_ptr<FramedSocket> ack_to, const wire::Ack& ack) {
  merger_->Flush([this](const MergedFrame& f) { EnqueueFrame(f); });
  Item end;
  end.kind = Item::kEnd;
  end.ack_to = std::move(ack_to);
  end.ack = ack;
  end.samples = take_samples_;
  Enqueue(std::move(end));
  if (Status s = Sync(); !s) log_("session " + id_ + ": " + s.error().message);
  capture_log_.Close();
  merger_.reset();
}

void Session::Close() {
  if (!merger_) return;
  EndTake({}, {});
  // Wait for the pool to write the take (shutdown must not lose it).
  std::unique_lock lock(mutex_);
  wake_.wait(lock, [&] { return queue_.empty(); });
}

void Session::EnqueueFrame(const MergedFrame& frame, bool live) {
  Item item;
  item.frame = frame;
  item.live = live;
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
  if (pause && capture_) capture_->PauseReading();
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
      asio::post(io_, [this] {
        if (capture_) capture_->ResumeReading();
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
      asio::post(io_, [this, to = item.ack_to, ack = item.ack] {
        take_ended_ = !merger_;  // unless another take has begun meanwhile
        SendStatus(nullptr);
        if (auto s = to.lock()) {
          wire::Envelope e;
          *e.mutable_ack() = ack;
          s->Send(e);
        }
      });
      return;
  }
}

void Session::OnPose(std::shared_ptr<wire::Envelope> pose, int64_t received_us) {
  asio::post(io_, [this, pose = std::move(pose), received_us] {
    const double start = SteadySeconds();
    pose->mutable_pose()->set_server_time_us(WallClockMicros());
    const uint64_t dropped = room_->Broadcast(*pose, true);
    if (vmc_) {
      if (Status s = vmc_->Send(skeleton_info_, pose->pose()); !s) {
        log_("session " + id_ + ": " + s.error().message);
      }
    }
    const double end = SteadySeconds();
    std::lock_guard lock(mutex_);
    counters_.dropped_poses += dropped;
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
  asio::post(io_, [this, segment] { room_->RememberSegment(segment); });
}

void Session::OnPosture(int64_t recording_id, const PostureSegment& posture, int64_t start_us) {
  if (!options_.history || !recording_id) return;
  if (Status s = options_.history->AddPosture(recording_id, posture, start_us); !s) {
    log_(s.error().message);
  }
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
  posture_ = {};  // the next take shows its own
  posture_seconds_ = {};
}

void Session::AddViewer(std::shared_ptr<FramedSocket> socket, bool may_acknowledge) {
  wire::Envelope status = MakeStatus();
  room_->Add(std::move(socket), may_acknowledge, &status);
}

void Session::RemoveViewer(FramedSocket* socket) {
  room_->Remove(socket);
}

wire::Envelope Session::MakeStatus() {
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
  {
    std::lock_guard lock(mutex_);
    if (merger_) {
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
    s->set_reconstruction_lag(lag_s_);
    counters_.stages.ForEach(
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

Status Session::OnAlertAck(const wire::AlertAck& ack, const std::string& by) {
  return room_->Acknowledge(ack, by);
}

void Session::Tick() {
  bool paused;
  {
    std::lock_guard lock(mutex_);
    pose_rate_ = static_cast<double>(counters_.poses - poses_at_last_tick_);
    poses_at_last_tick_ = counters_.poses;
    paused = intake_paused_;
  }
  if (paused && capture_) {
    wire::Envelope hb;
    hb.mutable_heartbeat()->set_time_us(WallClockMicros());
    capture_->Send(hb);
  }
  if (merger_) {
    const SiteMask missing = merger_->seen() & ~merger_->live();
    if (const SiteMask lost = missing & ~reported_missing_; lost.any()) {
      Raise("remote_lost", AlertSeverity::kWarning,
            "no data from the " + SiteList(lost) + " remote; reconstructing without it");
    }
    if (const SiteMask back = reported_missing_ & ~missing; back.any()) {
      Raise("remote_back", AlertSeverity::kInfo, "the " + SiteList(back) + " remote is back");
    }
    reported_missing_ = missing;
  }
  double lag;
  {
    std::lock_guard lock(mutex_);
    lag = lag_s_;
  }
  if (lag > options_.lag_alert_seconds && !lag_reported_) {
    lag_reported_ = true;
    Raise("reconstruction_behind", AlertSeverity::kWarning,
          "the reconstruction is " + std::to_string(lag).substr(0, 4) + " s behind real time");
  } else if (lag < options_.lag_alert_seconds / 2) {
    lag_reported_ = false;
  }
  // Silence counts, not only a closed link: a link that blackholes stays
  // open until the idle timeout. A link paused on purpose is not silent.
  // The steady clock: a wall clock step is not silence.
  const double now = SteadySeconds();
  if (capture_ && paused) capture_heard_s_ = now;
  const bool quiet =
      capture_heard_s_ > 0 && now - capture_heard_s_ > options_.offline_alert_seconds;
  if (quiet && !offline_reported_ && !take_ended_) {
    Raise("capture_offline", AlertSeverity::kWarning,
          "no data from the capture node for " +
              std::to_string(static_cast<int>(options_.offline_alert_seconds)) + " s");
    offline_reported_ = true;
  } else if (!quiet && offline_reported_ && capture_) {
    // The same link speaks again (TCP outlasted the outage): no reconnection tells it.
    Raise("capture_online", AlertSeverity::kInfo, "the capture node is back");
    offline_reported_ = false;
  }
  SendStatus(nullptr);
}

SessionCounters Session::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

}  // namespace posewatch
