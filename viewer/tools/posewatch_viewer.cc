// posewatch-viewer: one session's reconstructed body, live, in 3D.
//
//   posewatch-viewer --server HOST:PORT --session ID --token TOKEN
//                    [--headless --frames N --screenshot out.png] [--record out.bvh]
//
// Drag with the left button to turn around the body, scroll to zoom.

#include <epoxy/gl.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <csignal>
#include <cstdio>
#include <thread>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "common/motion/pose_recording.h"
#include "common/skeleton/forward_kinematics.h"
#include "viewer/link/viewer_link.h"
#include "viewer/render/offscreen_target.h"
#include "viewer/render/scene_renderer.h"
#include "viewer/render/text_overlay.h"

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
    if (last_sequence_ && pose.sequence() != last_sequence_ + 1) {
      gaps_ += pose.sequence() > last_sequence_ ? pose.sequence() - last_sequence_ - 1 : 0;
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

// Joint positions (metres) of a received pose.
void PoseToBody(const SkeletonInfo& sk, const wire::PoseFrame& pose, BodyPose* body) {
  const size_t n = sk.skeleton.joints.size();
  std::vector<glm::dquat> local(n), global_rot(n);
  std::vector<glm::dvec3> translations(n), global(n);
  glm::dvec3 root;
  PoseFromWire(pose, &root, &local);
  for (size_t j = 0; j < n; ++j)
    translations[j] = sk.skeleton.joints[j].offset * sk.metres_per_unit;
  translations[0] = root;
  ForwardKinematicsJob job{&sk.skeleton, local, translations, global, global_rot};
  if (!job.Run()) return;
  body->joints.resize(n);
  body->parents.resize(n);
  for (size_t j = 0; j < n; ++j) {
    body->joints[j] = glm::vec3(global[j]);
    body->parents[j] = sk.skeleton.joints[j].parent;
  }
}

std::string SiteNames(uint32_t mask) {
  std::string s;
  for (int i = 0; i < kSensorSiteCount; ++i) {
    if (!(mask >> i & 1)) continue;
    if (!s.empty()) s += ", ";
    s += SiteName(static_cast<SensorSite>(i));
  }
  return s;
}

void Overlay(const LinkSnapshot& snap, const std::string& session, TextOverlay* text) {
  const glm::vec3 white(0.95f), grey(0.7f), amber(1, 0.7f, 0.2f), red(1, 0.35f, 0.3f);
  float y = 12;
  auto line = [&](const std::string& s, const glm::vec3& c) {
    text->Add(12, y, s, c);
    y += 22;
  };
  line("posewatch  session " + session, white);
  if (!snap.connected) {
    line("link down: " + (snap.problem.empty() ? std::string("connecting") : snap.problem), red);
  } else {
    char buf[160];
    std::snprintf(buf, sizeof(buf), "link: %.0f poses/s, latency p50 %.1f ms p99 %.1f ms%s",
                  snap.pose_rate, snap.latency_p50_ms, snap.latency_p99_ms,
                  snap.status.capture_connected() ? "" : ", capture node offline");
    line(buf, snap.status.capture_connected() ? grey : amber);
  }
  if (snap.pose && snap.skeleton) {
    const auto& labels = snap.skeleton->action_labels;
    const uint32_t a = snap.pose->action();
    char buf[160];
    std::snprintf(buf, sizeof(buf), "action: %s (%.0f%%)",
                  a < labels.size() ? labels[a].c_str() : "?", 100.0 * snap.pose->confidence());
    line(buf, white);
  }
  if (uint32_t missing = snap.status.missing_sites())
    line("missing remotes: " + SiteNames(missing), amber);
  if (snap.status.take_ended()) line("take ended", grey);
  const size_t shown = std::min<size_t>(snap.alerts.size(), 4);
  for (size_t i = snap.alerts.size() - shown; i < snap.alerts.size(); ++i) {
    const wire::Alert& al = snap.alerts[i];
    line("alert: " + al.kind() + ": " + al.message(),
         al.severity() == wire::SEVERITY_CRITICAL ? red : amber);
  }
}

struct MouseState {
  OrbitCamera* camera = nullptr;
  bool dragging = false;
  double x = 0, y = 0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posewatch-viewer: a session's reconstructed body, live"};
  std::string server = "127.0.0.1:7420", session, token, screenshot, record;
  bool headless = false, exit_when_ended = false;
  int frames = 0, width = 960, height = 720;
  double timeout = 120;
  app.add_option("--server", server, "HOST:PORT of posewatch-server")->capture_default_str();
  app.add_option("--session", session, "session (patient) id")->required();
  app.add_option("--token", token, "the session's access token")->required();
  app.add_flag("--headless", headless, "render off-screen (under Xvfb without a display)");
  app.add_option("--frames", frames, "stop after rendering this many poses");
  app.add_option("--screenshot", screenshot, "write the last rendered frame as PNG");
  app.add_option("--record", record, "write every pose received as BVH on exit");
  app.add_flag("--exit-when-ended", exit_when_ended, "stop when the capture node's take has ended");
  app.add_option("--timeout", timeout, "headless: give up after this many seconds")
      ->capture_default_str();
  app.add_option("--width", width)->capture_default_str();
  app.add_option("--height", height)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  Result<HostPort> hp = ParseHostPort(server);
  if (!hp) return Fail("--server: " + hp.error().message);

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  Recorder recorder;
  LinkOptions lo;
  lo.server = *hp;
  lo.session = session;
  lo.token = token;
  ViewerLink link(
      lo, record.empty()
              ? ViewerLink::PoseSink()
              : [&](const SkeletonInfo& s, const wire::PoseFrame& p) { recorder.Add(s, p); });
  link.Start();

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
  GLFWwindow* window =
      glfwCreateWindow(width, height, ("posewatch - " + session).c_str(), nullptr, nullptr);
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
    MouseState mouse{&camera};
    glfwSetWindowUserPointer(window, &mouse);
    glfwSetMouseButtonCallback(window, [](GLFWwindow* w, int button, int action, int) {
      auto* m = static_cast<MouseState*>(glfwGetWindowUserPointer(w));
      if (button == GLFW_MOUSE_BUTTON_LEFT) m->dragging = action == GLFW_PRESS;
      glfwGetCursorPos(w, &m->x, &m->y);
    });
    glfwSetCursorPosCallback(window, [](GLFWwindow* w, double x, double y) {
      auto* m = static_cast<MouseState*>(glfwGetWindowUserPointer(w));
      if (m->dragging) m->camera->Turn(float(x - m->x) * -0.01f, float(y - m->y) * 0.01f);
      m->x = x;
      m->y = y;
    });
    glfwSetScrollCallback(window, [](GLFWwindow* w, double, double dy) {
      static_cast<MouseState*>(glfwGetWindowUserPointer(w))->camera->Zoom(dy > 0 ? 0.9f : 1.1f);
    });

    BodyPose body;
    uint64_t rendered_pose = 0;
    int rendered = 0;
    const auto started = std::chrono::steady_clock::now();
    if (headless) (*target)->Bind();
    while (!g_stop && !glfwWindowShouldClose(window)) {
      const LinkSnapshot snap = link.Snapshot();
      if (snap.refused) {
        status = Fail(snap.problem);
        break;
      }
      const bool fresh = snap.pose && snap.skeleton && snap.poses != rendered_pose;
      if (fresh) {
        PoseToBody(*snap.skeleton, *snap.pose, &body);
        if (!body.joints.empty()) camera.Follow(body.joints[0], rendered == 0 ? 1.0f : 0.05f);
      }
      int fb_w = width, fb_h = height;
      if (!headless) glfwGetFramebufferSize(window, &fb_w, &fb_h);
      if (!headless || fresh) {
        (*scene)->Draw(camera, fb_w, fb_h, body.joints.empty() ? nullptr : &body);
        Overlay(snap, session, text->get());
        (*text)->Draw(fb_w, fb_h);
        if (fresh) {
          rendered_pose = snap.poses;
          ++rendered;
        }
      }
      const bool enough = frames > 0 && rendered >= frames;
      const bool ended = exit_when_ended && snap.status.take_ended() && snap.poses > 0;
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
  link.Stop();
  const std::vector<double> latencies = link.Latencies();
  if (!latencies.empty()) {
    std::vector<double> sorted = latencies;
    std::sort(sorted.begin(), sorted.end());
    spdlog::info("latency sample sent -> pose received over {} poses: p50 {:.2f} ms, p99 {:.2f} ms",
                 sorted.size(), sorted[sorted.size() / 2], sorted[sorted.size() * 99 / 100]);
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
