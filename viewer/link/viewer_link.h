#pragma once
// The viewer's link to the server, on its own thread: says hello as a
// viewer of one session, takes the skeleton, then pose frames, status and
// alerts; reconnects by itself with back-off. The render loop reads a
// snapshot; every pose received is also handed to an optional sink (the
// --record BVH) in arrival order, on the link's thread.

#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

#include "proto/client_connection.h"
#include "proto/wire_convert.h"

namespace posewatch {

struct LinkOptions {
  std::vector<ServerAddress> servers;  // tried in turn (ClientOptions)
  std::string session;
  std::string token;
  std::string client_name = "posewatch-viewer";
  double max_backoff_seconds = 4;
  double heartbeat_seconds = 1;
  int64_t replay_recording = 0;  // watch this recording instead of the live session
  double replay_speed = 1;
};

struct LinkSnapshot {
  bool connected = false;
  std::string problem;           // why the link is down, or the server's refusal
  int64_t down_since_us = 0;     // wall clock: since when the link is down (0 while up)
  bool may_acknowledge = false;  // the server says this credential may acknowledge alerts
  bool refused = false;
  std::shared_ptr<const SkeletonInfo> skeleton;
  uint64_t skeleton_version = 0;  // changes when a new skeleton arrives
  std::optional<wire::PoseFrame> pose;
  uint64_t poses = 0;
  wire::SessionStatus status;
  std::deque<wire::Alert> alerts;                 // newest last
  double latency_p50_ms = 0, latency_p99_ms = 0;  // sample sent -> pose received, last poses
  double pose_rate = 0;                           // received per second
  std::optional<wire::HistoryReply> history;      // once asked for and answered
  std::optional<wire::ReplayStatus> replay;       // when watching a recording
};

// The alerts a viewer keeps, and which goes when one more comes.
inline constexpr size_t kKeptAlerts = 20;
void DropOneAlert(std::deque<wire::Alert>* alerts);

class ViewerLink {
 public:
  using PoseSink = std::function<void(const SkeletonInfo&, const wire::PoseFrame&)>;
  ViewerLink(LinkOptions options, PoseSink sink);
  ~ViewerLink();

  void Start();
  void Stop();
  LinkSnapshot Snapshot() const;
  // Sends MESSAGE (an alert acknowledgement, a history request) when connected.
  void Send(const wire::Envelope& message);
  // All latencies measured so far, in ms (for the end-of-run report).
  std::vector<double> Latencies() const;

 private:
  wire::Envelope Hello() const;
  bool OnDown(const std::string& why);
  void OnMessage(const wire::Envelope& m);

  LinkOptions options_;
  PoseSink sink_;
  asio::io_context io_;
  ClientConnection link_;
  std::thread thread_;
  std::optional<asio::executor_work_guard<asio::io_context::executor_type>> work_;

  mutable std::mutex mutex_;
  LinkSnapshot snapshot_;
  std::vector<double> latencies_;
  std::deque<int64_t> arrivals_;
};

}  // namespace posewatch
