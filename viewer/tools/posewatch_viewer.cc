// posewatch-viewer: one session's reconstructed body, live, in 3D; or a
// recorded one, replayed through the same rendering.
//
//   posewatch-viewer --server HOST:PORT --session ID --token-file FILE
//                    [--headless --frames N --screenshot out.png] [--record out.bvh]
//                    [--vmc HOST[:PORT]]
//   posewatch-viewer --server HOST:PORT --session ID --token-file FILE --history
//   posewatch-viewer --server HOST:PORT --session ID --token-file FILE --recording N [--speed X]
//   posewatch-viewer --replay RECORDING.bvh [--speed X]
//
// Live: drag to turn around the body, scroll to zoom, A acknowledges the
// newest open alert, C closes it, ? shows the keys. Replay (a recording on the server, listed
// by --history, or a local BVH): space pauses, left/right seek 5 s, up/down
// double or halve the speed.

#include <epoxy/gl.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <csignal>
#include <cstdio>
#include <ctime>
#include <map>
#include <thread>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "common/motion/pose_recording.h"
#include "common/util/install_paths.h"
#include "common/util/utc_time.h"
#include "proto/client_options.h"
#include "proto/vmc/vmc_sender.h"
#include "viewer/link/viewer_link.h"
#include "viewer/render/offscreen_target.h"
#include "viewer/render/scene_renderer.h"
#include "viewer/render/text_overlay.h"
#include "viewer/view/frame_source.h"
#include "viewer/view/screen_layout.h"

namespace {

using namespace posewatch;

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) {
  g_stop = 1;
}

std::string g_glfw_error;
void OnGlfwError(int, const char* message) {
  g_glfw_error = message;
}

int Fail(const std::string& message) {
  spdlog::error("{}", message);
  return 1;
}

// Every pose the viewer receives, in arrival order, for --record.
class Recorder {
 public:
  void Add(const SkeletonInfo& skeleton, const wire::PoseFrame& pose) {
    std::lock_guard lock(mutex_);
    if (!recording_) {
      recording_.emplace(skeleton.skeleton, skeleton.metres_per_unit, 1.0 / skeleton.frame_rate);
    }
    if (last_sequence_ && pose.sequence() > last_sequence_ + 1) {
      gaps_ += pose.sequence() - last_sequence_ - 1;
    }
    last_sequence_ = pose.sequence();
    PoseFromWire(pose, &root_, &rotations_);
    recording_->Append(root_, rotations_);
  }
  Status Write(const std::filesystem::path& path) {
    std::lock_guard lock(mutex_);
    if (!recording_) return Error{"no pose was received: " + path.string() + " not written"};
    if (gaps_) spdlog::warn("{} poses were dropped on the way (a slow link)", gaps_);
    return recording_->Write(path);
  }
  int frames() {
    std::lock_guard lock(mutex_);
    return recording_ ? recording_->frames() : 0;
  }

 private:
  std::mutex mutex_;
  std::optional<PoseRecording> recording_;
  uint64_t last_sequence_ = 0, gaps_ = 0;
  glm::dvec3 root_;
  std::vector<glm::dquat> rotations_;
};

// --history: asks the server, prints, exits.
int PrintHistory(ViewerLink* link, double timeout) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  bool asked = false;
  for (;;) {
    LinkSnapshot s = link->Snapshot();
    if (s.refused) return Fail(s.problem);
    if (s.connected && !asked) {
      wire::Envelope e;
      e.mutable_history_request();
      link->Send(e);
      asked = true;
    }
    if (s.history) {
      const wire::HistoryReply& h = *s.history;
      if (!h.error().empty()) return Fail(h.error());
      // The server sends the newest of each; it says how many older ones it left out.
      const auto older = [](uint32_t n) {
        if (n) std::printf("  (%u older ones: posewatch-history on the server has them)\n", n);
      };
      std::printf("recordings:\n");
      older(h.older_recordings());
      for (const auto& r : h.recordings()) {
        // From the network: a time gmtime cannot break down prints as "?".
        const std::string when = FormatUtc(static_cast<std::time_t>(r.started_time_us() / 1000000),
                                           "%Y-%m-%d %H:%M:%SZ");
        std::printf("  #%lld  %s  %-11s %6lld poses  %s\n", static_cast<long long>(r.id()),
                    when.c_str(), r.state().c_str(), static_cast<long long>(r.poses()),
                    r.folder().c_str());
      }
      std::printf("days:\n");
      older(h.older_days());
      for (const auto& d : h.days()) {
        std::printf("  %s  walking %.0f s, %d steps, %d sit-to-stand, %d alerts;", d.day().c_str(),
                    d.walking_seconds(), d.steps(), d.sit_to_stand(), d.alerts());
        std::map<std::string, double> sorted(d.seconds().begin(), d.seconds().end());
        for (const auto& [label, sec] : sorted) std::printf(" %s %.0f s", label.c_str(), sec);
        if (!d.posture_seconds().empty()) std::printf("; posture:");
        for (const char* p : {"upright", "sitting", "lying"}) {
          const auto it = d.posture_seconds().find(p);
          if (it != d.posture_seconds().end()) std::printf(" %s %.0f s", p, it->second);
        }
        std::printf("\n");
      }
      std::printf("alerts:\n");
      older(h.older_alerts());
      for (const auto& a : h.alerts()) {
        std::printf("  #%llu %s (%s) at %.1f s: %s%s\n", static_cast<unsigned long long>(a.id()),
                    a.kind().c_str(),
                    a.state() == wire::ALERT_OPEN           ? "open"
                    : a.state() == wire::ALERT_ACKNOWLEDGED ? "acknowledged"
                                                            : "closed",
                    a.time(), a.message().c_str(),
                    a.acknowledged_by().empty() ? "" : (" [" + a.acknowledged_by() + "]").c_str());
      }
      return 0;
    }
    if (g_stop || std::chrono::steady_clock::now() > deadline) {
      return Fail("no history from the server (" + (s.problem.empty() ? "timeout" : s.problem) +
                  ")");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

struct InputState {
  OrbitCamera* camera = nullptr;
  bool dragging = false;
  double x = 0, y = 0;
  FrameSource* source = nullptr;
  bool help = false;
};

void OnKey(GLFWwindow* w, int key, int, int action, int) {
  if (action != GLFW_PRESS) return;
  FrameSource* source = static_cast<InputState*>(glfwGetWindowUserPointer(w))->source;
  switch (key) {
    case GLFW_KEY_SPACE:
      return source->OnReplayKey(ReplayKey::kPause);
    case GLFW_KEY_LEFT:
      return source->OnReplayKey(ReplayKey::kBack);
    case GLFW_KEY_RIGHT:
      return source->OnReplayKey(ReplayKey::kForward);
    case GLFW_KEY_UP:
      return source->OnReplayKey(ReplayKey::kFaster);
    case GLFW_KEY_DOWN:
      return source->OnReplayKey(ReplayKey::kSlower);
    default:
      return;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posewatch-viewer: a session's reconstructed body, live or replayed"};
  std::vector<std::string> servers = {"127.0.0.1:7420"};
  std::string session, token_file, screenshot, record, replay_file;
  std::string skeletons = DefaultSkeletonDir();
  const char* env_user = std::getenv("USER");
  std::string user = env_user ? env_user : "viewer";
  bool headless = false, exit_when_ended = false, history = false;
  int frames = 0, width = 960, height = 720;
  double timeout = 120, speed = 1;
  app.add_option("--server", servers,
                 "HOST:PORT of posewatch-server; several (a cluster's edges) are tried in turn")
      ->capture_default_str();
  app.add_option("--session", session, "session (patient) id");
  ClientTlsOptions tls;
  AddClientOptions(app, &tls, &token_file);
  app.add_flag("--headless", headless, "render off-screen (under Xvfb without a display)");
  app.add_option("--frames", frames, "stop after rendering this many poses");
  app.add_option("--screenshot", screenshot, "write the last rendered frame as PNG");
  app.add_option("--record", record, "write every pose received as BVH on exit");
  std::string vmc_address;
  app.add_option("--vmc", vmc_address,
                 "also send every pose received to an avatar tool over VMC: HOST[:PORT] "
                 "(port 39539 when left out)");
  app.add_flag("--exit-when-ended", exit_when_ended, "stop when the capture node's take has ended");
  app.add_flag("--history", history, "print the patient's recordings, days and alerts, and exit");
  app.add_option("--user", user, "who acknowledges alerts from this viewer")->capture_default_str();
  int64_t recording = 0;
  app.add_option("--recording", recording, "watch this recording of the session (see --history)");
  app.add_option("--replay", replay_file, "replay a local BVH (a session's poses.bvh)");
  app.add_option("--speed", speed, "replay speed")->capture_default_str();
  app.add_option("--skeletons", skeletons, "skeleton mapping folder (replay)")
      ->capture_default_str();
  app.add_option("--timeout", timeout, "headless or --history: give up after this many seconds")
      ->capture_default_str();
  app.add_option("--width", width)->capture_default_str();
  app.add_option("--height", height)->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const SourceOptions source_options{headless, exit_when_ended};
  std::unique_ptr<FrameSource> source;
  if (!replay_file.empty()) {
    Result<std::unique_ptr<FrameSource>> r =
        LocalReplaySource(replay_file, skeletons, speed, source_options);
    if (!r) return Fail(r.error().message);
    source = std::move(*r);
  } else if (session.empty()) {
    return Fail("--session is required (or --replay FILE)");
  }

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  Recorder recorder;
  std::unique_ptr<VmcSender> vmc;
  if (!vmc_address.empty()) {
    Result<std::unique_ptr<VmcSender>> opened = VmcSender::Open(vmc_address);
    if (!opened) return Fail("--vmc: " + opened.error().message);
    vmc = std::move(*opened);
    spdlog::info("sending poses over VMC to {}", vmc->address());
  }
  const auto sink = [&](const SkeletonInfo& s, const wire::PoseFrame& p) {
    if (!record.empty()) recorder.Add(s, p);
    if (vmc) {
      if (Status sent = vmc->Send(s, p); !sent) spdlog::warn("{}", sent.error().message);
    }
  };
  std::unique_ptr<ViewerLink> link;
  if (!source) {
    Result<std::string> token = ReadClientToken(token_file);
    if (!token) return Fail(token.error().message);
    Result<std::vector<ServerAddress>> to = ParseServers(servers, tls);
    if (!to) return Fail(to.error().message);
    LinkOptions lo{std::move(*to), session, *token};
    lo.replay_recording = recording;
    lo.replay_speed = speed;
    link = std::make_unique<ViewerLink>(
        lo, record.empty() && !vmc ? ViewerLink::PoseSink() : ViewerLink::PoseSink(sink));
    link->Start();
    if (history) return PrintHistory(link.get(), timeout);
    source = LinkSource(link.get(), session, user, source_options);
  }

  glfwSetErrorCallback(OnGlfwError);
  if (!glfwInit()) {
    return Fail("cannot open a display (" + g_glfw_error +
                "); set DISPLAY, or run headless under `xvfb-run -a`");
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_SAMPLES, headless ? 0 : 4);
  if (headless) glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
  const std::string title = "posewatch - " + (replay_file.empty() ? session : replay_file);
  GLFWwindow* window = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
  if (!window) {
    glfwTerminate();
    return Fail("cannot create an OpenGL 3.3 core window: " + g_glfw_error);
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(1);
  int status = 0;
  {
    Result<std::unique_ptr<SceneRenderer>> scene = SceneRenderer::Create();
    Result<std::unique_ptr<TextOverlay>> text = TextOverlay::Create();
    Result<std::unique_ptr<OffscreenTarget>> target =
        headless ? OffscreenTarget::Create(width, height)
                 : Result<std::unique_ptr<OffscreenTarget>>(std::unique_ptr<OffscreenTarget>());
    if (!scene || !text || !target) {
      return Fail(!scene  ? scene.error().message
                  : !text ? text.error().message
                          : target.error().message);
    }
    OrbitCamera camera;
    InputState input{&camera, false, 0, 0, source.get()};
    glfwSetWindowUserPointer(window, &input);
    glfwSetKeyCallback(window, OnKey);
    // Letters as typed, not key positions: A is A on any keyboard layout.
    glfwSetCharCallback(window, [](GLFWwindow* w, unsigned int c) {
      auto* input = static_cast<InputState*>(glfwGetWindowUserPointer(w));
      if (c == '?') input->help ^= true;
      if (c == 'a' || c == 'A') input->source->OnAlertKey(false);
      if (c == 'c' || c == 'C') input->source->OnAlertKey(true);
    });
    glfwSetMouseButtonCallback(window, [](GLFWwindow* w, int button, int action, int) {
      auto* m = static_cast<InputState*>(glfwGetWindowUserPointer(w));
      if (button == GLFW_MOUSE_BUTTON_LEFT) m->dragging = action == GLFW_PRESS;
      glfwGetCursorPos(w, &m->x, &m->y);
    });
    glfwSetCursorPosCallback(window, [](GLFWwindow* w, double x, double y) {
      auto* m = static_cast<InputState*>(glfwGetWindowUserPointer(w));
      if (m->dragging) m->camera->Turn(float(x - m->x) * -0.01f, float(y - m->y) * 0.01f);
      m->x = x;
      m->y = y;
    });
    glfwSetScrollCallback(window, [](GLFWwindow* w, double, double dy) {
      static_cast<InputState*>(glfwGetWindowUserPointer(w))->camera->Zoom(dy > 0 ? 0.9f : 1.1f);
    });

    BodyPose body;
    ScreenLayout layout;
    int rendered = 0;
    const auto started = std::chrono::steady_clock::now();
    auto last = started;
    if (headless) (*target)->Bind();
    while (!g_stop && !glfwWindowShouldClose(window)) {
      const auto now = std::chrono::steady_clock::now();
      const ViewFrame frame =
          source->Next(std::chrono::duration<double>(now - last).count(), &body);
      last = now;
      if (frame.refused) {
        status = Fail(*frame.refused);
        break;
      }
      const bool fresh = frame.fresh, ended = frame.ended;
      if (fresh && !body.joints.empty())
        camera.Follow(body.joints[0], rendered == 0 ? 1.0f : 0.05f);
      int fb_w = width, fb_h = height;
      if (!headless) glfwGetFramebufferSize(window, &fb_w, &fb_h);
      if (!headless || fresh) {
        (*scene)->Draw(camera, fb_w, fb_h, body.joints.empty() ? nullptr : &body);
        LayOutScreen(frame, fb_w, fb_h, input.help, &layout);
        for (const ScreenBox& b : layout.boxes)
          (*text)->AddBox(b.x, b.y, b.width, b.height, b.colour);
        for (const ScreenText& t : layout.texts) (*text)->Add(t.x, t.y, t.text, t.colour, t.scale);
        (*text)->Draw(fb_w, fb_h);
        if (fresh) ++rendered;
      }
      const bool enough = frames > 0 && rendered >= frames;
      const bool too_long =
          headless &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() >
              timeout;
      if (enough || ended || too_long) {
        if (too_long && rendered == 0) {
          status = Fail("no pose within " + std::to_string(int(timeout)) + " s");
        } else if (!screenshot.empty()) {
          // Before the swap: the frame just drawn is still in the buffer.
          if (Status s = OffscreenTarget::SavePng(fb_w, fb_h, screenshot); !s) {
            status = Fail(s.error().message);
          } else {
            spdlog::info("screenshot: {} ({} poses rendered)", screenshot, rendered);
          }
        }
        break;
      }
      if (headless) {
        glfwPollEvents();
        std::this_thread::sleep_for(std::chrono::milliseconds(fresh ? 0 : 2));
      } else {
        glfwSwapBuffers(window);
        glfwPollEvents();
      }
    }
  }
  if (link) {
    link->Stop();
    std::vector<double> sorted = link->Latencies();
    if (!sorted.empty()) {
      std::sort(sorted.begin(), sorted.end());
      spdlog::info(
          "latency sample sent -> pose received over {} poses: p50 {:.2f} ms, p99 {:.2f} ms",
          sorted.size(), sorted[sorted.size() / 2], sorted[sorted.size() * 99 / 100]);
    }
  }
  if (!record.empty()) {
    if (Status s = recorder.Write(record); !s) {
      status = Fail(s.error().message);
    } else {
      spdlog::info("recorded {} poses in {}", recorder.frames(), record);
    }
  }
  glfwDestroyWindow(window);
  glfwTerminate();
  return status;
}
