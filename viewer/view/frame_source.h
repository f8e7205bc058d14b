#pragma once
// Where the viewer's frames come from: the live session, a recording that
// the server replays, or a BVH replayed here. The window's loop asks its
// source for the frame to show and passes the keys on; it does not know
// which kind it has.

#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include <glm/gtc/quaternion.hpp>

#include "common/skeleton/skeleton.h"
#include "common/util/result.h"
#include "viewer/link/viewer_link.h"
#include "viewer/render/body_pose.h"
#include "viewer/view/activity_strip.h"
#include "viewer/view/alert_banner.h"
#include "viewer/view/body_shape.h"
#include "viewer/view/overlay_lines.h"
#include "viewer/view/replay_control.h"

namespace posewatch {

struct ViewFrame {
  bool fresh = false;                  // the body holds a pose not shown yet
  bool ended = false;                  // the take or the replay is over
  std::optional<std::string> refused;  // the server refused us: stop, saying this
  Lines lines;
  std::optional<Banner> banner;  // an open alert, live
  ActivityStrip strip;           // live: the take's activities so far
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The frame to show, DT seconds of wall time after the last one; BODY is
  // updated when the frame is fresh.
  virtual ViewFrame Next(double dt, BodyPose* body) = 0;
  virtual void OnReplayKey(ReplayKey key) = 0;
  // Acknowledges the newest open alert, or with CLOSE closes the newest one.
  virtual void OnAlertKey(bool close) = 0;
};

struct SourceOptions {
  bool headless = false;         // a local replay moves one frame per frame shown
  bool exit_when_ended = false;  // say ended when the take or the replay is over
};

// Live, or a recording on the server (LinkOptions.replay_recording): the
// same link, and the server's ReplayStatus says which. LINK outlives it;
// USER names who acknowledges alerts.
std::unique_ptr<FrameSource> LinkSource(ViewerLink* link, std::string session, std::string user,
                                        SourceOptions options);

// FILE (a session's poses.bvh) replayed here, matched to a mapping in SKELETONS.
Result<std::unique_ptr<FrameSource>> LocalReplaySource(const std::filesystem::path& file,
                                                       const std::filesystem::path& skeletons,
                                                       double speed, SourceOptions options);

}  // namespace posewatch
