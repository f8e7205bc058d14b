#include "viewer/view/frame_source.h"

#include <set>

#include <spdlog/spdlog.h>

#include "common/bvh/bvh_reader.h"
#include "common/motion/pose_track.h"
#include "common/skeleton/skeleton_mapping.h"

namespace posewatch {
namespace {

class Link final : public FrameSource {
 public:
  Link(ViewerLink* link, std::string session, std::string user, SourceOptions options)
      : link_(link), session_(std::move(session)), user_(std::move(user)), options_(options) {}

  ViewFrame Next(double, BodyPose* body) override {
    ViewFrame out;
    const LinkSnapshot snap = link_->Snapshot();
    if (snap.refused) {
      out.refused = snap.problem;
      return out;
    }
    // Alerts go to the log too (headless viewers, and a record of what was
    // shown), and so does the raw reason behind the link trouble in words.
    for (const wire::Alert& a : snap.alerts) {
      if (!logged_alerts_.insert(a.id()).second) continue;
      spdlog::warn("alert #{} {} at {:.1f} s: {}", a.id(), a.kind(), a.time(), a.message());
    }
    if (snap.problem != logged_problem_) {
      if (!snap.problem.empty()) spdlog::warn("link: {}", snap.problem);
      logged_problem_ = snap.problem;
    }
    out.fresh = snap.pose && snap.skeleton && snap.poses != shown_;
    if (out.fresh) {
      if (snap.skeleton_version != shape_version_) {
        shape_ = BodyShape(snap.skeleton->skeleton, snap.skeleton->metres_per_unit,
                           snap.skeleton->humanoid);
        shape_version_ = snap.skeleton_version;
      }
      PoseFromWire(*snap.pose, &root_, &rotations_);
      shape_.Pose(root_, rotations_, body);
      shown_ = snap.poses;
    }
    if (snap.replay) {
      const ReplayState r = State(*snap.replay);
      out.lines.Add(ReplayLine("of recording " + std::to_string(snap.replay->recording()), r),
                    kWhite);
      out.lines.Add(std::string(kReplayKeys), kGrey);
      out.ended = options_.exit_when_ended && r.paused && r.time >= r.duration && snap.poses > 0;
    } else {
      const int64_t now = WallClockMicros();
      LiveOverlay(snap, session_, now, &out.lines);
      out.banner = AlertBanner(snap.alerts, snap.may_acknowledge, now);
      out.strip = MakeActivityStrip(snap.status);
      out.ended = options_.exit_when_ended && snap.status.take_ended() && snap.poses > 0;
    }
    return out;
  }

  void OnReplayKey(ReplayKey key) override {
    const LinkSnapshot snap = link_->Snapshot();
    if (!snap.replay) return;
    // Every request restates start, speed and pause.
    const ReplayState s = Apply(State(*snap.replay), key);
    wire::Envelope e;
    wire::ReplayRequest* r = e.mutable_replay_request();
    r->set_recording(snap.replay->recording());
    r->set_start(s.time);
    r->set_speed(s.speed);
    r->set_paused(s.paused);
    link_->Send(e);
  }

  void OnAlertKey(bool close) override {
    const LinkSnapshot snap = link_->Snapshot();
    // A family credential is refused by the server; its banner says so.
    if (snap.replay || !snap.may_acknowledge) return;
    if (const std::optional<uint64_t> id = AlertKeyTarget(snap.alerts, close)) {
      wire::Envelope e;
      e.mutable_alert_ack()->set_id(*id);
      e.mutable_alert_ack()->set_by(user_);
      e.mutable_alert_ack()->set_close(close);
      link_->Send(e);
    }
  }

 private:
  static ReplayState State(const wire::ReplayStatus& r) {
    return {r.time(), r.duration(), r.speed(), r.paused()};
  }

  ViewerLink* link_;
  std::string session_, user_;
  SourceOptions options_;
  std::set<uint64_t> logged_alerts_;
  std::string logged_problem_;
  uint64_t shown_ = 0;  // the link's pose count when the body was last updated
  BodyShape shape_;
  uint64_t shape_version_ = 0;  // the link's skeleton_version that SHAPE_ is of
  glm::dvec3 root_{};
  std::vector<glm::dquat> rotations_;
};

class LocalReplay final : public FrameSource {
 public:
  LocalReplay(std::string name, const Take& take, double metres_per_unit,
              const std::vector<std::string>& humanoid, double speed, SourceOptions options)
      : name_(std::move(name)),
        track_(ToPoseTrack(take)),
        shape_(take.skeleton, metres_per_unit, humanoid),
        metres_per_unit_(metres_per_unit),
        options_(options) {
    state_.duration = track_.frame_count / track_.frame_rate;
    state_.speed = speed;
  }

  ViewFrame Next(double dt, BodyPose* body) override {
    ViewFrame out;
    // Headless replays move one frame per frame shown, at any speed.
    const double step = options_.headless ? 1 / track_.frame_rate : dt;
    if (Advance(&state_, step * state_.speed)) ended_ = true;
    out.ended = ended_ && (options_.headless || options_.exit_when_ended);
    const int f =
        std::min(track_.frame_count - 1, static_cast<int>(state_.time * track_.frame_rate));
    shape_.Pose(track_.Translations(f)[0] * metres_per_unit_, track_.Rotations(f), body);
    out.fresh = true;
    out.lines.Add(ReplayLine(name_, state_), kWhite);
    out.lines.Add(std::string(kReplayKeys), kGrey);
    return out;
  }

  void OnReplayKey(ReplayKey key) override {
    state_ = Apply(state_, key);
    if (!state_.paused) ended_ = false;
  }
  void OnAlertKey(bool) override {}

 private:
  std::string name_;
  PoseTrack track_;
  BodyShape shape_;
  double metres_per_unit_;
  SourceOptions options_;
  ReplayState state_;
  bool ended_ = false;
};

}  // namespace

std::unique_ptr<FrameSource> LinkSource(ViewerLink* link, std::string session, std::string user,
                                        SourceOptions options) {
  return std::make_unique<Link>(link, std::move(session), std::move(user), options);
}

Result<std::unique_ptr<FrameSource>> LocalReplaySource(const std::filesystem::path& file,
                                                       const std::filesystem::path& skeletons,
                                                       double speed, SourceOptions options) {
  Result<Take> take = ReadBvhFile(file);
  if (!take) return take.error();
  if (take->frame_count == 0) return Error{file.string() + ": no frames to replay"};
  Result<std::vector<SkeletonMapping>> mappings = LoadMappings(skeletons);
  if (!mappings) return mappings.error();
  Result<const SkeletonMapping*> mapping = FindMapping(*mappings, take->skeleton, file.string());
  if (!mapping) return mapping.error();
  // A rig the mapping does not fit joint for joint is drawn whole.
  Result<JointMap> joints = ResolveMapping(**mapping, take->skeleton);
  return std::unique_ptr<FrameSource>(std::make_unique<LocalReplay>(
      file.filename().string(), *take, (*mapping)->metres_per_unit,
      joints ? joints->humanoid : std::vector<std::string>(), speed, options));
}

}  // namespace posewatch
