#include "server/session/take_pipeline.h"

#include "common/util/steady_seconds.h"

namespace posewatch {

TakePipeline::TakePipeline(DatabaseSets& dbs, TakePipelineOptions options, TakeOutput& out,
                           Logger log)
    : dbs_(dbs),
      db_(dbs.default_db()),
      options_(std::move(options)),
      out_(out),
      log_(std::move(log)) {}

void TakePipeline::Start(const TakeStart& start) {
  // Made before the first frame arrives, so it does not delay that frame.
  bvh_path_ = start.bvh_path;
  recording_id_ = start.recording_id;
  take_start_us_ = 0;
  worn_ = start.worn;
  rec_.reset();
  set_db_.reset();
  monitor_.reset();
  reconstruct_ = worn_.sites.size() >= 2;
  ReconstructorOptions mean = options_.reconstructor;
  mean.method = Method::kMeanPose;
  Result<std::unique_ptr<Reconstructor>> r = Reconstructor::Create(db_, mean);
  if (!r) {
    log_(r.error().message);
    return;
  }
  trunk_ = std::move(*r);
  trunk_pose_ = trunk_->MakePose();
  channels_ = std::make_unique<PoseChannels>(db_.skeleton, db_.mapping.metres_per_unit);
  bvh_ = std::make_unique<BvhStream>();
  poses_ = 0;
  Status opened = bvh_->Open(bvh_path_, db_.skeleton, 1.0 / db_.params.rate);
  bvh_error_ = opened ? "" : opened.error().message;
  monitor_ = std::make_unique<SurveillanceMonitor>(options_.alert_rules, options_.labels,
                                                   options_.min_segment_seconds);
}

void TakePipeline::MakeReconstruction() {
  bool never = false;
  std::shared_ptr<const MotionDatabase> d = dbs_.Get(worn_, &never);
  reconstruct_ = !never;
  if (!d) return;
  reconstruct_ = false;
  Result<std::unique_ptr<Reconstructor>> r = Reconstructor::Create(*d, options_.reconstructor);
  if (!r) {
    log_(r.error().message + "; the trunk's posture only");
    return;
  }
  set_db_ = std::move(d);
  rec_ = std::move(*r);
  pose_ = rec_->MakePose();
  log_("reconstructing from " + worn_.name);
}

void TakePipeline::ReportSegment(const std::optional<ActivitySegment>& closed, bool live) {
  if (!closed || !live) return;
  out_.OnSegment(recording_id_, *closed,
                 take_start_us_ + static_cast<int64_t>(closed->start * 1e6));
}

void TakePipeline::ReportPosture(const PostureSegment& p) {
  out_.OnPosture(recording_id_, p, take_start_us_ + static_cast<int64_t>(p.start * 1e6));
}

void TakePipeline::Emit(const PoseFrame& p, const MergedFrame& from, bool live) {
  auto env = std::make_shared<wire::Envelope>();
  wire::PoseFrame* w = env->mutable_pose();
  w->set_sequence(++sequence_);
  w->set_time(p.time);
  PoseToWire(p.root_position, p.rotations, w);
  w->set_action(static_cast<uint32_t>(p.label));
  w->set_confidence(p.confidence);
  w->set_missing_sites(p.missing_sites);
  w->set_source_sent_time_us(from.sent_time_us);
  w->set_trunk_only(rec_ == nullptr);
  // Recorded as the viewers receive it (through the wire's floats).
  PoseFromWire(*w, &root_, &rotations_);
  ++poses_;
  if (bvh_error_.empty()) {
    if (Status s = bvh_->Append((*channels_)(root_, rotations_)); !s)
      bvh_error_ = s.error().message;
  }
  if (live) out_.OnPose(std::move(env), from.received_us);
}

void TakePipeline::Push(const MergedFrame& f, bool live) {
  if (reconstruct_ && monitor_) MakeReconstruction();
  if (!monitor_) return;
  if (take_start_us_ == 0)
    take_start_us_ = f.host_time_us - static_cast<int64_t>(f.input.time * 1e6);
  // The rules see the reconstruction's pose of this frame; a trunk-only
  // pose shows the trunk as this frame left it.
  alerts_.clear();
  std::optional<PostureSegment> held;
  TakeProgress progress;
  const auto surveil = [&] {
    const double start = SteadySeconds();
    held = monitor_->PushFrame(f.input, f.host_time_us, f.health, &alerts_);
    progress.surveillance_seconds = SteadySeconds() - start;
  };
  const double start = SteadySeconds();
  if (rec_) {
    rec_->PushSample(f.input, [&](const PoseFrame& p) {
      ReportSegment(monitor_->PushPose(p), live);
      Emit(p, f, live);
    });
    surveil();
  } else {
    surveil();
    trunk_->PushSample(f.input, [&](const PoseFrame& p) {
      trunk_pose_ = p;
      ReportSegment(monitor_->PushTrunkPose(&trunk_pose_), live);
      Emit(trunk_pose_, f, live);
    });
  }
  progress.reconstruction_seconds = SteadySeconds() - start - progress.surveillance_seconds;
  if (live) {
    if (held) ReportPosture(*held);
    for (const AlertEvent& e : alerts_) out_.OnAlert(e);
    progress.lag_seconds = (WallClockMicros() - f.sent_time_us) * 1e-6;
  }
  progress.time = f.input.time;
  if (const auto& current = monitor_->timeline().current()) progress.activity = &*current;
  if (const auto& open = monitor_->posture().open_segment()) progress.posture = *open;
  progress.posture_seconds = monitor_->posture().Seconds();
  out_.OnProgress(progress);
}

void TakePipeline::End(int64_t samples) {
  bool written = false;
  int64_t poses = 0;
  if (monitor_) {
    PoseFrame& last = rec_ ? pose_ : trunk_pose_;
    const MergedFrame none;  // the flushed poses complete no received frame
    while ((rec_ ? rec_ : trunk_)->Flush(&last)) {
      ReportSegment(rec_ ? monitor_->PushPose(last) : monitor_->PushTrunkPose(&last), true);
      Emit(last, none, true);
    }
    alerts_.clear();
    monitor_->Finish(&alerts_);
    for (const AlertEvent& e : alerts_) out_.OnAlert(e);
    ReportSegment(monitor_->timeline().Finish(), true);
    const size_t held = monitor_->posture().segments().size();
    monitor_->posture().Finish();
    if (monitor_->posture().segments().size() > held) {
      ReportPosture(monitor_->posture().segments().back());
    }
    poses = poses_;
    Status s = bvh_error_.empty() ? bvh_->Finish() : Status(Error{bvh_error_});
    if (!s) {
      log_(s.error().message);
      // The capture log still holds every sample: the take can be rebuilt from it.
      out_.OnAlert({"recording_failed",
                    AlertSeverity::kCritical,
                    0,
                    "the reconstructed take could not be written (" + s.error().message +
                        "); its capture log is kept",
                    {}});
    } else {
      written = true;
      log_("take recorded, " + std::to_string(poses) + " poses in " + bvh_path_.string());
    }
  }
  rec_.reset();
  set_db_.reset();
  trunk_.reset();
  channels_.reset();
  bvh_.reset();
  monitor_.reset();
  out_.OnTakeEnded(recording_id_, written, samples, poses);
}

}  // namespace posewatch
