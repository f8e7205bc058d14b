#include "server/session/capture_intake.h"

#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <limits>
#include <optional>
#include <semaphore>
#include <utility>

#include "common/util/file_io.h"
#include "common/util/steady_seconds.h"
#include "common/util/utc_time.h"

namespace posewatch {
namespace {

std::string SiteList(const SiteMask& m) {
  std::string s;
  for (int i = 0; i < kSensorSiteCount; ++i) {
    if (!m[i]) continue;
    if (!s.empty()) s += ", ";
    s += SiteName(static_cast<SensorSite>(i));
  }
  return s;
}

SitePositions PositionsOf(const SampleIntake& intake) {
  SitePositions p;
  for (int site = 0; site < kSensorSiteCount; ++site) p[site] = intake.sequence(site);
  return p;
}

}  // namespace

CaptureIntake::CaptureIntake(asio::io_context& io, std::string session_id,
                             const MotionDatabase& default_db, const SessionOptions& options,
                             IntakeOutput& out, Logger log)
    : id_(std::move(session_id)),
      db_(default_db),
      options_(options),
      out_(out),
      log_(std::move(log)),
      intake_(options_.intake),
      durable_(options_.intake),
      sync_timer_(io),
      io_(io) {}

wire::Ack CaptureIntake::Positions() const {
  wire::Ack ack;
  for (int s = 0; s < kSensorSiteCount; ++s) {
    if (durable_.sequence(s) == 0) continue;
    wire::StreamPosition* p = ack.add_received();
    p->set_site(s);
    p->set_sequence(durable_.sequence(s));
  }
  return ack;
}

bool CaptureIntake::CaptureBusy(const std::string& credential) const {
  return capture_ && capture_->open() && credential != capture_credential_;
}

wire::Welcome CaptureIntake::AttachCapture(std::shared_ptr<FramedSocket> socket, uint64_t run_id,
                                           const std::string& credential, SiteMask worn) {
  if (capture_ && capture_.get() != socket.get()) {
    // Replaced first: closing runs the old link's close handler, whose
    // DetachCapture then finds it is not the capture link any more.
    std::shared_ptr<FramedSocket> old = std::exchange(capture_, socket);
    {
      std::lock_guard lock(counters_mutex_);
      decoded_before_ += old->decode_seconds();
    }
    old->Close("replaced by a new link");
  }
  capture_ = std::move(socket);
  if (rebuild_) capture_->PauseReading();  // read once the resumed take's frames are in
  capture_credential_ = credential;
  capture_heard_s_ = SteadySeconds();
  paused_ = false;                  // a new link is read
  if (rebuild_) PostRebuildStep();  // the session forgets a pause for a new link
  end_pending_ = false;             // a take's end not acknowledged is sent again
  if (offline_reported_) Raise("capture_online", AlertSeverity::kInfo, "the capture node is back");
  offline_reported_ = false;
  // A node from before Hello.sites says nothing: any site is taken from it,
  // and it is reconstructed as the default set.
  const SiteMask admitted = worn.any() ? worn : SiteMask().set();
  worn = WornOrDefault(worn);
  if (run_id != run_id_) {
    // Another run of the node: the take in progress is over (written by the
    // worker in its turn; the io thread does not wait for it).
    if (merger_) EndTake({}, nullptr);
    run_id_ = run_id;
    worn_ = worn;
    intake_ = durable_ = SampleIntake(options_.intake, admitted);
    // The last run's batches on their way to the replica are its node's to resend.
    awaiting_.clear();
    if (replica_) replica_->Forget();
    stored_.Clear();
    conflict_reported_ = false;
    const Status resumed = Resume(TakeStored(run_id));
    logged_ = PositionsOf(intake_);
    if (!resumed) {
      // Not known yet what is held: refused, and resumed again when the node comes back.
      run_id_ = 0;
      StorageFailed(resumed.error());
    }
  } else if (worn != worn_) {
    // The same run with other remotes: a take of the new set.
    if (merger_) EndTake({}, nullptr);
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
  out_.StatusChanged();
  return w;
}

void CaptureIntake::HeardFromCapture(FramedSocket* from) {
  if (capture_.get() == from) capture_heard_s_ = SteadySeconds();
}

bool CaptureIntake::DetachCapture(FramedSocket* socket) {
  if (capture_.get() != socket) return false;
  {
    std::lock_guard lock(counters_mutex_);
    decoded_before_ += socket->decode_seconds();
  }
  capture_.reset();
  paused_ = false;
  if (rebuild_) PostRebuildStep();  // the session forgets a pause for a new link
  out_.StatusChanged();
  return true;
}

void CaptureIntake::PauseReading() {
  paused_ = true;
  if (capture_) capture_->PauseReading();
}

void CaptureIntake::ResumeReading() {
  paused_ = false;
  if (rebuild_) return PostRebuildStep();  // the link is read once it is done
  if (capture_) capture_->ResumeReading();
}

SiteMask CaptureIntake::WornOrDefault(SiteMask worn) const {
  if (worn.none()) {
    for (SensorSite site : db_.layout.sensors.sites) worn.set(static_cast<int>(site));
  }
  return worn;
}

bool CaptureIntake::ReadBack(uint64_t run_id, SiteMask worn, std::string* why) {
  const auto waits_for = [&](std::string what) {
    if (why) *why = std::move(what);
    // The node is here, waiting: not silent, so not offline.
    if (capture_heard_s_ > 0) capture_heard_s_ = SteadySeconds();
    return false;
  };
  if (rebuild_ && (end_when_rebuilt_ || run_id != run_id_ || WornOrDefault(worn) != worn_)) {
    return waits_for("rebuilding the reconstruction of the take of run " +
                     std::to_string(rebuild_->run_id) + " resumed here");
  }
  if (run_id == run_id_) return true;  // nothing to resume: the run goes on
  if (takeover_failed_ && takeover_failed_->run_id == run_id &&
      SteadySeconds() - takeover_failed_->at_s < options_.takeover_retry_seconds) {
    return waits_for("the take of run " + std::to_string(run_id) +
                     " could not be written here from the cluster's stream (" +
                     takeover_failed_->why + "); it is tried again shortly");
  }
  // Before anything is read, so that the welcome waits for the replica. If
  // it cannot be opened, the attach tries again and refuses the node, saying why.
  if (!OpenReplica()) return true;
  CollectRead(std::chrono::duration<double>(0));
  if (read_ && read_->run_id == run_id) return true;
  const std::string reading = "reading back what is stored of run " + std::to_string(run_id);
  if (reading_.valid()) return waits_for(reading);  // another hello's read: not waited for again
  read_.reset();
  log_(reading + " (its capture node is welcomed once it is read)");
  reading_ = std::async(std::launch::async, [this, run_id, replica = replica_.get(),
                                             generation = read_generation_.load()] {
    // A few at a time: they share the disk and the cores with the reconstruction.
    static std::counting_semaphore<> readers(2);
    readers.acquire();
    struct Release {
      ~Release() { readers.release(); }
    } release;
    StoredRun stored;
    try {
      // Given up, or the intake gone, while it waited: not read at all.
      if (generation == read_generation_) stored = ReadStored(run_id, replica, generation);
    } catch (const std::exception& e) {  // out of memory, or the file system's
      stored = StoredRun();
      stored.unreadable = Error{"cannot read back what is stored of run " + std::to_string(run_id) +
                                ": " + e.what()};
    }
    stored.run_id = run_id;
    stored.generation = generation;
    stored.read_s = SteadySeconds();  // an error too is kept for the node's next hello
    return stored;
  });
  CollectRead(std::chrono::duration<double>(options_.read_back_wait_seconds));
  return (read_ && read_->run_id == run_id) || waits_for(reading);
}

void CaptureIntake::ForgetReadBack() {
  read_.reset();
  ++read_generation_;  // and the read in progress
}

void CaptureIntake::CollectRead(std::chrono::duration<double> wait) {
  if (!reading_.valid() || reading_.wait_for(wait) != std::future_status::ready) return;
  StoredRun stored = reading_.get();
  if (stored.generation == read_generation_) read_ = std::move(stored);
}

CaptureIntake::StoredRun CaptureIntake::TakeStored(uint64_t run_id) {
  // Asked for without ReadBack: what is read in the meantime is waited for.
  CollectRead(std::chrono::hours(1));
  std::optional<StoredRun> read = std::exchange(read_, std::nullopt);
  if (read && read->run_id == run_id) return std::move(*read);
  if (Status s = OpenReplica(); !s) {
    StoredRun unopened;
    unopened.unreadable = s.error();
    return unopened;
  }
  return ReadStored(run_id, replica_.get(), read_generation_);
}

CaptureIntake::StoredRun CaptureIntake::ReadStored(uint64_t run_id, SampleReplica* replica,
                                                   uint64_t generation) const {
  // Every recording of this run holds samples that were acknowledged (a run
  // is split into takes by server restarts): all of them set the positions,
  // so none is asked for again. The newest folder, if it is this run's and
  // unfinished, is carried on.
  StoredRun stored;
  stored.run_id = run_id;
  stored.scanned.restored = SampleIntake(options_.intake);
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(options_.data_dir / id_, ec)) {
    std::error_code not_dir;
    if (!e.is_directory(not_dir) || e.path().filename().string().starts_with(".")) continue;
    if (e.path().filename() > stored.newest.filename()) stored.newest = e.path();
    Result<std::string> run = ReadFile(e.path() / "run");
    if (run && std::strtoull(run->c_str(), nullptr, 10) == run_id) stored.takes.push_back(e.path());
  }
  std::sort(stored.takes.begin(), stored.takes.end());
  // Alerts of the resume go to the take it carries on.
  if (options_.history && !stored.takes.empty() && stored.takes.back() == stored.newest) {
    Result<std::optional<RecordingRow>> row = options_.history->FindRecording(stored.newest);
    if (row && *row) stored.recording_id = (*row)->id;
  }
  if (replica) {
    // Another server took this run (and is gone): its take goes on here,
    // written from the replica as it is read. (It stays if the node does
    // not come back: a take of the run that its next resume carries on.)
    std::unique_ptr<TakenOver> taken;
    const bool take_over = stored.takes.empty();
    // Given up meanwhile: another server may store more of the run, so this
    // read is not used, and must not write a take from it.
    const auto stale = [&] { return generation != read_generation_; };
    const auto take = [&](wire::SampleBatch& batch) {
      if (stale()) return false;  // nothing of it is used: not read on
      if (!take_over || !stored.not_taken_over.empty()) return true;
      if (!taken) {
        Result<std::unique_ptr<TakenOver>> begun = BeginTakeOver(run_id);
        if (!begun) {
          stored.not_taken_over = begun.error().message;
          return true;
        }
        taken = std::move(*begun);
      }
      if (Status s = taken->log.Append(batch); !s) stored.not_taken_over = s.error().message;
      return true;
    };
    Result<ReplicatedRun> r = Error{"not read"};
    try {
      r = replica->Run(run_id, take);
    } catch (...) {
      if (taken) AbandonTakeOver(*taken);
      throw;
    }
    if (!r || !stored.not_taken_over.empty() || stale()) {
      if (taken) AbandonTakeOver(*taken);
      taken.reset();
    }
    if (!r) {
      stored.unreadable = r.error();  // it may hold what the node was told is safe
      return stored;
    }
    stored.replicated = *r;
    if (taken) {
      Result<std::optional<std::filesystem::path>> dir =
          EndTakeOver(run_id, *taken, r->batches, generation, &stored.recording_id);
      if (!dir || !*dir) AbandonTakeOver(*taken);
      if (!dir) stored.not_taken_over = dir.error().message;
      if (dir && *dir) stored.takes.push_back(stored.newest = **dir);
    }
  }
  if (generation != read_generation_) return stored;  // not used
  for (const std::filesystem::path& take : stored.takes) {
    // Made durable now, whatever the last server managed: the welcome will say it is held.
    if (Status s = SyncFile(take / "capture.pwlog"); !s) log_(s.error().message);
    if (Status s = ScanTake(take, replica != nullptr, stored); !s) {
      stored.unreadable_logs.push_back("cannot read " + take.string() +
                                       " back: " + s.error().message);
    }
  }
  return stored;
}

Status CaptureIntake::ScanTake(const std::filesystem::path& take, bool replicated,
                               StoredRun& stored) {
  SampleLogReader log;
  if (Status s = log.Open(take / "capture.pwlog"); !s) return s;
  StoredRun::Scanned& scan = stored.scanned;
  // A take is taken whole or not at all: what its log held before a bad
  // record is not counted either. Kept to undo it (without the batches the
  // stream lacks: what this take adds of them is cut off).
  std::vector<StoredRun::Unreplicated> unreplicated = std::exchange(scan.unreplicated, {});
  StoredRun::Scanned before = scan;
  const size_t unreplicated_before = unreplicated.size();
  scan.unreplicated = std::move(unreplicated);
  const auto undo = [&](const Error& e) {
    std::vector<StoredRun::Unreplicated> kept = std::move(scan.unreplicated);
    kept.erase(kept.begin() + static_cast<std::ptrdiff_t>(unreplicated_before), kept.end());
    scan = std::move(before);
    scan.unreplicated = std::move(kept);
    return Status(e);
  };
  const bool carried_on = take == stored.newest;
  if (carried_on) scan.before_newest = PositionsOf(scan.restored);
  SampleIntake before_batch = scan.restored;
  int64_t in_take = 0;
  size_t batches = 0;
  wire::SampleBatch b;
  for (;;) {
    Result<bool> more = log.Next(&b);
    if (!more) return undo(more.error());
    if (!*more) break;
    ++batches;
    bool unreplicated = false;
    in_take += b.samples_size();
    for (const wire::SensorSample& s : b.samples()) {
      if (s.site() >= static_cast<uint32_t>(kSensorSiteCount)) {
        if (scan.skipped++ == 0)
          scan.first_bad = "site " + std::to_string(s.site()) + " out of range";
        continue;
      }
      const int site = static_cast<int>(s.site());
      unreplicated |= s.sequence() > stored.replicated.held[site];
      // Samples that are not valid (written by an older server) keep their
      // place in the sequence but are never replayed, nor set the clock.
      Status v = ValidateSample(s);
      scan.restored.Restore(site, s.sequence(), v ? s.host_time_us() : -1);
      scan.fingerprints.Remember(s);
      if (!v) {
        if (scan.skipped++ == 0) scan.first_bad = v.error().message;
        scan.skipped_in_newest += carried_on;
      }
    }
    // Kept: the tail an earlier server may have died before replicating.
    if (replicated && unreplicated)
      scan.unreplicated.push_back({b, before_batch, scan.restored, in_take, carried_on});
    before_batch = scan.restored;
  }
  if (carried_on) {
    stored.carried_on =
        StoredRun::CarriedOn{log.good_bytes(), log.file_bytes(), log.torn_tail(), batches, in_take};
  }
  return {};
}

Status CaptureIntake::Resume(StoredRun stored) {
  recording_id_ = stored.recording_id;
  if (stored.unreadable) return *stored.unreadable;
  // Going on without it would leave what the stream holds out of the
  // recording for good: refused, and taken over again when the node is back.
  if (!stored.not_taken_over.empty()) {
    takeover_failed_ = TakeoverFailed{stored.run_id, SteadySeconds(), stored.not_taken_over};
    return Error{stored.not_taken_over};
  }
  takeover_failed_.reset();
  const std::filesystem::path& newest = stored.newest;
  const ReplicatedRun& in_replica = stored.replicated;
  if (in_replica.after_gap || in_replica.unusable) {
    Raise("recording_damaged", AlertSeverity::kWarning,
          "the cluster's stream holds " + std::to_string(in_replica.after_gap) +
              " batches of this run after one it lacks, and " +
              std::to_string(in_replica.unusable) +
              " unusable messages: they are not counted as stored");
  }
  const SitePositions& replicated = in_replica.held;
  for (const std::string& why : stored.unreadable_logs)
    Raise("recording_damaged", AlertSeverity::kWarning, why);
  // The log holds what an earlier server stored and may have died before
  // replicating: sent again, as the same batches (the replica drops a copy).
  const SampleIntake fresh = intake_;  // this node's limits and sites, nothing held
  const auto held_as = [&fresh](const SampleIntake& restored) {
    SampleIntake held = fresh;
    held.Restore(restored);
    return held;
  };
  StoredRun::Scanned& scan = stored.scanned;
  for (const StoredRun::Unreplicated& u : scan.unreplicated) {
    if (awaiting_.empty()) durable_ = held_as(u.before);
    published_ = replica_->Publish(run_id_, u.batch, PositionsOf(u.before));
    awaiting_.push_back({published_, held_as(u.after), u.carried_on ? u.in_take : 0,
                         u.carried_on ? takes_started_ + 1 : 0});
  }
  intake_.Restore(scan.restored);
  stored_ = std::move(scan.fingerprints);
  const std::optional<StoredRun::CarriedOn>& last = stored.carried_on;
  // The replica holds more of the run than this server's logs: another
  // server owned it meanwhile (and has those samples). They are not asked
  // for again; this recording goes on without them.
  std::string elsewhere;
  for (int site = 0; site < kSensorSiteCount; ++site) {
    if (replicated[site] <= intake_.sequence(site)) continue;
    elsewhere +=
        (elsewhere.empty() ? "" : ", ") + std::string(SiteName(static_cast<SensorSite>(site))) +
        " " + std::to_string(intake_.sequence(site) + 1) + "-" + std::to_string(replicated[site]);
    intake_.Restore(site, replicated[site], -1);
    for (Awaiting& a : awaiting_) a.intake.Restore(site, replicated[site], -1);
  }
  if (!elsewhere.empty()) {
    Raise("recording_damaged", AlertSeverity::kWarning,
          "samples " + elsewhere +
              " of this run were recorded by another server (they are in the cluster's stream), "
              "not in this recording");
  }
  // Else what the replica is given again is acknowledged once it holds
  // it: not waited for here, where every session of the server would wait
  // (the node sends it again meanwhile, and the log holds it once).
  if (awaiting_.empty()) durable_ = intake_;
  if (scan.skipped) {
    log_("skipped " + std::to_string(scan.skipped) +
         " invalid samples of the run's capture logs (first: " + scan.first_bad + ")");
  }
  // Alerted for the take carried on only: older takes were reported when they were resumed.
  if (scan.skipped_in_newest) {
    Raise("recording_damaged", AlertSeverity::kWarning,
          std::to_string(scan.skipped_in_newest) +
              " invalid samples in the resumed recording were skipped");
  }
  // The log as it was read, a piece at a time: what is appended from now on is not in it.
  auto rebuild = std::make_unique<Rebuild>();
  std::error_code ec;
  const bool finished = !last || std::filesystem::exists(newest / "poses.bvh", ec);
  Status readable;
  if (!finished) {
    readable = rebuild->log.Open(newest / "capture.pwlog", last->good_bytes);
    if (readable && rebuild->log.file_bytes() != last->good_bytes)
      readable = Error{"it is shorter than when it was read"};
    if (!readable) {
      Raise("recording_damaged", AlertSeverity::kWarning,
            "cannot read " + newest.string() + " back: " + readable.error().message);
    }
  }
  if (finished || !readable) {
    recording_id_ = 0;  // nothing to carry on: the next take gets its own
    for (Awaiting& a : awaiting_) a.take = 0, a.take_samples = 0;
    return {};
  }
  if (options_.history && recording_id_) {
    if (Status s = options_.history->ResumeRecording(recording_id_); !s) log_(s.error().message);
  }
  // The take was cut short (the server stopped): carry on recording it, and
  // rebuild the reconstruction from what it holds, for the BVH only.
  StartTake(newest, &*last);
  take_samples_ = synced_take_samples_ = last->samples;
  log_("resumed the take in " + newest.string() + " (" + std::to_string(last->batches) +
       " batches" + (last->torn_tail ? ", torn tail dropped" : "") + ")");
  rebuild_ = std::move(rebuild);
  rebuild_->run_id = run_id_;
  rebuild_->merged = scan.before_newest;
  rebuild_->started_s = SteadySeconds();
  if (capture_) capture_->PauseReading();
  PostRebuildStep();
  return {};
}

void CaptureIntake::PostRebuildStep() {
  if (rebuild_step_posted_) return;
  rebuild_step_posted_ = true;
  asio::post(io_, [this, alive = std::weak_ptr<char>(alive_)] {
    if (!alive.lock()) return;
    rebuild_step_posted_ = false;
    RebuildStep();
  });
}

void CaptureIntake::RebuildStep() {
  if (!rebuild_ || paused_) return;  // ResumeReading, or a new link, posts the next step
  Rebuilt(2000);                     // about 4 s of five remotes a step
  if (rebuild_ && !paused_) PostRebuildStep();
}

void CaptureIntake::FinishRebuild() {
  if (rebuild_) Rebuilt(std::numeric_limits<size_t>::max());
}

void CaptureIntake::Rebuilt(size_t samples) {
  wire::SampleBatch b;
  bool more = true;
  for (size_t merged_now = 0; more && merged_now < samples;) {
    Result<bool> next = rebuild_->log.Next(&b);
    if (!next) {
      // Read whole before, so the disk failed since: the BVH lacks the rest.
      Raise("recording_damaged", AlertSeverity::kWarning,
            "the resumed take's frames are rebuilt only in part: " + next.error().message);
    }
    more = next && *next;
    if (!more) break;
    merged_now += b.samples_size();
    for (const wire::SensorSample& s : b.samples()) {
      // What Resume skipped (and reported) is skipped here too.
      if (s.site() >= static_cast<uint32_t>(kSensorSiteCount)) continue;
      uint64_t& merged = rebuild_->merged[s.site()];
      if (s.sequence() <= merged) continue;
      merged = s.sequence();  // an invalid one too keeps its place, as Resume's scan did
      if (!ValidateSample(s)) continue;
      merger_->Add(static_cast<int>(s.site()), s.host_time_us(), ReadingFromWire(s), 0,
                   HealthFromWire(s));
    }
  }
  // The pipeline's queue may fill here, which pauses the intake (PauseReading).
  merger_->Drain([this](const MergedFrame& f) { out_.PushFrame(f, /*live=*/false); });
  if (more) return;
  rebuild_.reset();
  if (std::exchange(end_when_rebuilt_, false)) return EndTake({}, nullptr);
  if (capture_ && !paused_) capture_->ResumeReading();
}

std::filesystem::path CaptureIntake::NewTakeDir(uint64_t run_id, int64_t* recording_id) const {
  std::filesystem::path dir =
      options_.data_dir / id_ /
      (FormatUtc(std::time(nullptr), "%Y%m%dT%H%M%SZ") + "-" + std::to_string(run_id % 100000));
  // Two takes of one run in the same second get folders of their own.
  std::error_code exists;
  for (int n = 2; std::filesystem::exists(dir, exists); ++n) {
    dir =
        dir.parent_path() / (dir.filename().string().substr(0, dir.filename().string().rfind('.')) +
                             "." + std::to_string(n));
  }
  if (options_.history) {
    // Known to the history before it exists on disk.
    Result<int64_t> row = options_.history->BeginRecording(id_, run_id, dir, WallClockMicros());
    if (!row) log_(row.error().message);
    *recording_id = row ? *row : 0;
  }
  return dir;
}

Result<std::unique_ptr<CaptureIntake::TakenOver>> CaptureIntake::BeginTakeOver(
    uint64_t run_id) const {
  auto taken = std::make_unique<TakenOver>();
  taken->staging =
      options_.data_dir / id_ / (std::string(kTakeoverPrefix) + std::to_string(run_id));
  std::error_code ec;
  std::filesystem::remove_all(taken->staging, ec);  // one cut short by a crash
  std::filesystem::create_directories(taken->staging, ec);
  if (ec) return Error{taken->staging.string() + ": cannot create: " + ec.message()};
  if (Status s = taken->log.Open(taken->staging / "capture.pwlog", true); !s) return s.error();
  return taken;
}

Result<std::optional<std::filesystem::path>> CaptureIntake::EndTakeOver(
    uint64_t run_id, TakenOver& taken, size_t batches, uint64_t generation,
    int64_t* recording_id) const {
  // Written as this server's own log, which Resume then carries on as after a restart.
  Status s = taken.log.Sync();
  taken.log.Close();
  if (s) s = WriteFileAtomically(taken.staging / "run", std::to_string(run_id));
  if (s) s = SyncFile(taken.staging);
  if (!s) return s.error();
  if (generation != read_generation_) return std::optional<std::filesystem::path>();  // given up
  // Known to the history before it is a take on disk.
  const std::filesystem::path dir = NewTakeDir(run_id, recording_id);
  std::error_code ec;
  std::filesystem::rename(taken.staging, dir, ec);
  if (ec) return Error{dir.string() + ": cannot make the take taken over: " + ec.message()};
  // The take is whole in any case; only its folder's entry may not be durable yet.
  if (Status synced = SyncFile(dir.parent_path()); !synced) log_(synced.error().message);
  log_("took the run over from the replica: " + std::to_string(batches) +
       " batches another server stored, in " + dir.string());
  return std::optional<std::filesystem::path>(dir);
}

void CaptureIntake::AbandonTakeOver(TakenOver& taken) const {
  taken.log.Close();
  std::error_code ec;
  std::filesystem::remove_all(taken.staging, ec);
}

void CaptureIntake::StartTake(std::filesystem::path dir, const StoredRun::CarriedOn* logged) {
  const bool resumed = !dir.empty();
  take_dir_ = resumed ? std::move(dir) : NewTakeDir(run_id_, &recording_id_);
  std::error_code ec;
  std::filesystem::create_directories(take_dir_, ec);
  Status s = resumed ? Status() : WriteFileAtomically(take_dir_ / "run", std::to_string(run_id_));
  if (s) {
    s = logged ? capture_log_.Continue(take_dir_ / "capture.pwlog", logged->good_bytes,
                                       logged->file_bytes)
               : capture_log_.Open(take_dir_ / "capture.pwlog", false);
  }
  // The new folder and log are entries of their folders: synced too, or a
  // power cut could lose a take whose samples were acknowledged.
  if (s && !resumed) s = SyncFile(take_dir_);
  if (s && !resumed) s = SyncFile(take_dir_.parent_path());
  // Store() tries again with the first batch, and refuses the node until it can.
  if (!s) log_(s.error().message);
  merger_ = std::make_unique<StreamMerger>(options_.merger);
  ++takes_started_;
  take_samples_ = synced_take_samples_ = 0;
  reported_missing_.reset();
  take_ended_ = false;
  TakeStart start;
  start.bvh_path = take_dir_ / "poses.bvh";
  start.recording_id = recording_id_;
  std::vector<SensorSite> sites;
  for (int site = 0; site < kSensorSiteCount; ++site) {
    if (worn_[site]) sites.push_back(static_cast<SensorSite>(site));
  }
  start.worn = SensorSetForSites(std::move(sites));
  out_.StartTake(std::move(start));
  log_("take started with " + SiteList(worn_) + ", recording in " + take_dir_.string());
}

void CaptureIntake::OnSamples(FramedSocket* from, const wire::SampleBatch& batch) {
  if (from != capture_.get()) return;
  FinishRebuild();  // the link is paused meanwhile; should one come, after the take's frames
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
      std::lock_guard lock(counters_mutex_);
      counters_.refused += static_cast<uint64_t>(batch.samples_size());
    }
    if (admission.refusal == Admission::Refusal::kInvalid)
      return RefuseCapture(wire::ERROR_MALFORMED, admission.why);
    return Conflict(admission.why);
  }
  double stored = admitted, merged = admitted;
  if (fresh_.samples_size() > 0) {
    if (!merger_ && !TakeAllowed()) {
      return RefuseCapture(
          wire::ERROR_TOO_MANY,
          "takes are started too often here (" + std::to_string(static_cast<int>(kTakeBurst)) +
              " at once, then one every " + std::to_string(static_cast<int>(kTakeSeconds)) +
              " s); come back later");
    }
    if (!merger_) StartTake({});
    fresh_.set_sent_time_us(batch.sent_time_us());
    // A resend of what the log holds (the replica failed): logged and merged once.
    const wire::SampleBatch* unlogged = &fresh_;
    const auto logged = [&](const wire::SensorSample& s) {
      return s.sequence() <= logged_[s.site()];
    };
    if (std::any_of(fresh_.samples().begin(), fresh_.samples().end(), logged)) {
      // What the log holds is what the node must send again, to the bit.
      for (const wire::SensorSample& s : fresh_.samples()) {
        if (logged(s) && stored_.Conflicts(s)) {
          {
            std::lock_guard lock(counters_mutex_);
            counters_.refused += static_cast<uint64_t>(batch.samples_size());
          }
          return Conflict("a resend of " + std::string(SiteName(SensorSite(s.site()))) +
                          " sample " + std::to_string(s.sequence()) +
                          " differs from the one stored");
        }
      }
      unlogged_.Clear();
      unlogged_.set_sent_time_us(fresh_.sent_time_us());
      for (const wire::SensorSample& s : fresh_.samples()) {
        if (!logged(s)) *unlogged_.add_samples() = s;
      }
      unlogged = &unlogged_;
    }
    // Stored before anything else sees it; acknowledged once synced (and replicated).
    if (Status s = Store(*unlogged, fresh_, next); !s) return StorageFailed(s.error());
    intake_ = next;
    ScheduleSync();
    stored = SteadySeconds();
    const int64_t received_us = static_cast<int64_t>(arrived * 1e6);
    for (const wire::SensorSample& s : unlogged->samples()) {
      stored_.Remember(s);
      logged_[s.site()] = std::max(logged_[s.site()], s.sequence());
      merger_->Add(static_cast<int>(s.site()), s.host_time_us(), ReadingFromWire(s),
                   batch.sent_time_us(), HealthFromWire(s), received_us);
    }
    merger_->Drain([this](const MergedFrame& f) { out_.PushFrame(f, true); });
    merged = SteadySeconds();
  }
  {
    std::lock_guard lock(counters_mutex_);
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
    // With a replica, once it holds the rest too (OnReplicaChanged).
    end_pending_ = !awaiting_.empty();
    if (!end_pending_) AcknowledgeEnd();
  } else if (fresh_.samples_size() == 0 && !sync_pending_) {
    SendAck();  // only resends: what they repeat is stored and synced already
  }
}

bool CaptureIntake::TakeAllowed() {
  if (takes_.Take(SteadySeconds())) return true;
  if (!take_flood_reported_) {
    take_flood_reported_ = true;
    Raise("capture_conflict", AlertSeverity::kWarning,
          "the capture node of credential " + capture_credential_ +
              " ends its takes as fast as it starts them; it is refused a new take until a " +
              "while has passed (a device out of order, or not the patient's)");
  }
  return false;
}

void CaptureIntake::Conflict(const std::string& why) {
  // Not to be taken for a resend, and the clinic must know (once a run:
  // the impostor could come back again and again).
  if (!conflict_reported_) {
    Raise("capture_conflict", AlertSeverity::kWarning,
          "two devices send under capture credential " + capture_credential_ +
              ": revoke it (posewatch-server credentials revoke) and give the real device a "
              "new one; " +
              why);
  }
  conflict_reported_ = true;
  RefuseCapture(wire::ERROR_CONFLICT, why);
}

void CaptureIntake::AcknowledgeEnd() {
  wire::Envelope ack;
  *ack.mutable_ack() = Positions();
  // Acknowledged once the last poses are out, so a node that exits on
  // this acknowledgement leaves complete recordings behind.
  ack.mutable_ack()->set_end_of_take(true);
  if (merger_) return EndTake(capture_, &ack);
  if (capture_) capture_->Send(ack);
}

Status CaptureIntake::OpenReplica() {
  if (replica_ || !options_.replicas) return {};
  Result<std::unique_ptr<SampleReplica>> r =
      options_.replicas->Open(id_, [this, &io = io_, alive = std::weak_ptr<char>(alive_)] {
        asio::post(io, [this, alive] {
          if (alive.lock()) OnReplicaChanged();
        });
      });
  if (!r) return r.error();
  replica_ = std::move(*r);
  return {};
}

Status CaptureIntake::Store(const wire::SampleBatch& unlogged, const wire::SampleBatch& fresh,
                            const SampleIntake& next) {
  if (Status s = OpenReplica(); !s) return s;
  if (unlogged.samples_size() > 0 && !capture_log_.is_open()) {
    // Opening again after a failure appends after the last whole record.
    std::error_code ec;
    std::filesystem::create_directories(take_dir_, ec);
    if (ec) return Error{take_dir_.string() + ": cannot create: " + ec.message()};
    if (Status s = capture_log_.Open(take_dir_ / "capture.pwlog", false); !s) return s;
  }
  if (unlogged.samples_size() > 0) {
    if (Status s = capture_log_.Append(unlogged); !s) return s;
    take_samples_ += unlogged.samples_size();
  }
  if (replica_) {
    published_ = replica_->Publish(run_id_, fresh, PositionsOf(intake_));
    awaiting_.push_back({published_, next, take_samples_, takes_started_});
  }
  return {};
}

void CaptureIntake::StoredAgain() {
  if (!storage_failed_) return;
  storage_failed_ = false;
  Raise("recording_resumed", AlertSeverity::kInfo, "samples are stored again");
}

Status CaptureIntake::Sync() {
  sync_pending_ = false;
  const double start = SteadySeconds();
  Status synced = capture_log_.Sync();
  {
    std::lock_guard lock(counters_mutex_);
    counters_.stages.sync += SteadySeconds() - start;
  }
  if (Status s = synced; !s) {
    RollBack(false);  // what was written since the last sync may not be on disk
    return s;
  }
  if (!replica_) {
    if (take_samples_ != synced_take_samples_) StoredAgain();
    durable_ = intake_;
    synced_take_samples_ = take_samples_;
    return {};
  }
  synced_upto_ = published_;
  return Replicated();
}

Status CaptureIntake::Replicated() {
  Result<uint64_t> held = replica_->Held();
  if (!held) {
    RollBack(true);
    return held.error();
  }
  const uint64_t upto = std::min(*held, synced_upto_);
  while (!awaiting_.empty() && awaiting_.front().number <= upto) {
    durable_ = awaiting_.front().intake;
    if (awaiting_.front().take == takes_started_)
      synced_take_samples_ = awaiting_.front().take_samples;
    awaiting_.pop_front();
    StoredAgain();
  }
  return {};
}

void CaptureIntake::OnReplicaChanged() {
  const size_t before = awaiting_.size();
  if (before > 0) {
    if (Status s = Replicated(); !s) return StorageFailed(s.error());
  }
  if (EndIfDurable()) return;
  // Sync's own acknowledgement follows it; this one is for a replica slower than the disk.
  if (awaiting_.size() < before && !sync_pending_) SendAck();
}

bool CaptureIntake::EndIfDurable() {
  if (!end_pending_ || !awaiting_.empty()) return false;
  end_pending_ = false;
  AcknowledgeEnd();
  return true;
}

void CaptureIntake::RollBack(bool log_intact) {
  end_pending_ = false;  // the node sends the end again
  intake_ = durable_;
  if (!log_intact) {
    capture_log_.Close();
    take_samples_ = synced_take_samples_;
    logged_ = PositionsOf(durable_);
  }
  awaiting_.clear();
  if (replica_) replica_->Forget();
}

void CaptureIntake::ScheduleSync() {
  if (sync_pending_) return;
  sync_pending_ = true;
  sync_timer_.expires_after(
      std::chrono::microseconds(static_cast<int64_t>(options_.sync_interval_seconds * 1e6)));
  sync_timer_.async_wait([this](std::error_code ec) {
    if (ec || !sync_pending_) return;
    if (Status s = Sync(); !s) return StorageFailed(s.error());
    if (!EndIfDurable()) SendAck();
  });
}

void CaptureIntake::SendAck() {
  if (!capture_) return;
  wire::Envelope ack;
  *ack.mutable_ack() = Positions();
  capture_->Send(ack);
}

void CaptureIntake::StorageFailed(const Error& error) {
  if (!storage_failed_) {
    storage_failed_ = true;
    Raise("recording_failed", AlertSeverity::kCritical,
          "samples cannot be stored (" + error.message +
              "); the capture node keeps them until the server can store them again");
  }
  log_(error.message);
  RefuseCapture(wire::ERROR_STORAGE, "the server cannot store samples: " + error.message);
}

void CaptureIntake::RefuseCapture(wire::ErrorCode code, const std::string& why) {
  if (!capture_) return;
  wire::Envelope e;
  e.mutable_error()->set_code(code);
  e.mutable_error()->set_message(why);
  capture_->CloseWith(&e, why);
}

void CaptureIntake::EndTake(std::weak_ptr<FramedSocket> ack_to, const wire::Envelope* ack) {
  end_when_rebuilt_ = false;  // ended here: not again once rebuilt
  FinishRebuild();
  merger_->Flush([this](const MergedFrame& f) { out_.PushFrame(f, true); });
  std::optional<wire::Envelope> send;
  if (ack) send = *ack;
  out_.EndTake(take_samples_, [this, to = std::move(ack_to), send = std::move(send)] {
    take_ended_ = !merger_;  // unless another take has begun meanwhile
    out_.StatusChanged();
    if (auto s = to.lock(); s && send) s->Send(*send);
  });
  if (Status s = Sync(); !s) log_(s.error().message);
  capture_log_.Close();
  merger_.reset();
}

void CaptureIntake::Tick() {
  // A run read back for a node that did not come back for it is let go (it
  // holds the tail the stream lacks); if the node does come back, it is read again.
  CollectRead(std::chrono::duration<double>(0));
  if (read_ && SteadySeconds() - read_->read_s > kReadKeptSeconds) read_.reset();
  if ((paused_ || rebuild_) && capture_) {
    wire::Envelope hb;
    hb.mutable_heartbeat()->set_time_us(WallClockMicros());
    capture_->Send(hb);
  }
  // Not while rebuilding: the merger is in the take's past.
  if (merger_ && !rebuild_) {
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
  // Silence counts, not only a closed link: a link that blackholes stays
  // open until the idle timeout. A link paused on purpose is not silent.
  // The steady clock: a wall clock step is not silence.
  const double now = SteadySeconds();
  if (capture_ && (paused_ || rebuild_)) capture_heard_s_ = now;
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
}

void CaptureIntake::MovedTo(const std::string& server) {
  if (capture_ || !merger_ || end_when_rebuilt_) return;
  // A status NATS held back while that server was away may come just after
  // the node's link here dropped; one that has moved has been silent here longer.
  if (capture_heard_s_ > 0 && SteadySeconds() - capture_heard_s_ < options_.offline_alert_seconds)
    return;
  if (offline_reported_) {
    Raise("capture_online", AlertSeverity::kInfo,
          "the capture node is back, connected to server " + server);
  }
  offline_reported_ = false;
  capture_heard_s_ = 0;  // its silence here is no news any more
  GiveUp("the capture node is at server " + server + " now; its take goes on there");
}

double CaptureIntake::RebuildingFor() const {
  // Given up, no node waits for it.
  return rebuild_ && !end_when_rebuilt_ ? SteadySeconds() - rebuild_->started_s : 0;
}

bool CaptureIntake::HeardWithin(double seconds) const {
  return capture_ || (capture_heard_s_ > 0 && SteadySeconds() - capture_heard_s_ < seconds);
}

void CaptureIntake::GiveUp(const std::string& why) {
  RefuseCapture(wire::ERROR_BUSY, why);
  // Nothing more is acknowledged here: what the replica still answers is the new owner's.
  awaiting_.clear();
  end_pending_ = false;
  if (replica_) replica_->Forget();
  capture_heard_s_ = 0;  // its silence here is no news any more
  if (rebuild_)
    end_when_rebuilt_ = true;
  else
    Close();
  // Resumed afresh if the node comes back: from the logs and the replica.
  run_id_ = 0;
  ForgetReadBack();
  log_(why);
}

bool CaptureIntake::Close() {
  if (!merger_) return false;
  if (rebuild_) {
    // Rebuilding the rest at once could take minutes and queue it whole.
    if (Status s = Sync(); !s) log_(s.error().message);
    capture_log_.Close();
    rebuild_.reset();
    merger_.reset();
    end_when_rebuilt_ = false;
    log_("stopped while rebuilding the take in " + take_dir_.string() +
         ": the next start rebuilds it");
    return false;
  }
  EndTake({}, nullptr);
  return true;
}

void CaptureIntake::Raise(const std::string& kind, AlertSeverity severity,
                          const std::string& message) {
  out_.Alert({kind, severity, newest_seconds(), message, {}});
}

void CaptureIntake::DescribeCapture(wire::SessionStatus* s) const {
  s->set_capture_connected(capture_ != nullptr);
  if (merger_) {
    const SiteMask live = merger_->live();
    s->set_present_sites(static_cast<uint32_t>(live.to_ulong()));
    s->set_missing_sites(static_cast<uint32_t>((merger_->seen() & ~live).to_ulong()));
  }
  s->set_take_ended(take_ended_);
}

void CaptureIntake::AddCounters(SessionCounters* c) const {
  std::lock_guard lock(counters_mutex_);
  c->samples = counters_.samples;
  c->duplicates = counters_.duplicates;
  c->refused = counters_.refused;
  c->batches = counters_.batches;
  c->stages.decode = counters_.stages.decode;
  c->stages.intake = counters_.stages.intake;
  c->stages.store = counters_.stages.store;
  c->stages.sync = counters_.stages.sync;
  c->stages.merge = counters_.stages.merge;
}

}  // namespace posewatch
