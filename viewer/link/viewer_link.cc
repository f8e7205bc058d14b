#include "viewer/link/viewer_link.h"

#include <algorithm>

namespace posewatch {
namespace {

constexpr size_t kMaxLatencies = 1000000;

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

}  // namespace

ViewerLink::ViewerLink(LinkOptions options, PoseSink sink)
    : options_(std::move(options)),
      sink_(std::move(sink)),
      link_(
          io_,
          // Dead after 10 s of silence: the server echoes the heartbeats each second.
          {options_.servers, options_.heartbeat_seconds, 10, options_.max_backoff_seconds},
          [this] { return Hello(); }, [this](const wire::Envelope& m) { OnMessage(m); },
          [this](const std::string& why, double) { return OnDown(why); }) {}

ViewerLink::~ViewerLink() {
  Stop();
}

void ViewerLink::Start() {
  {
    std::lock_guard lock(mutex_);
    snapshot_.down_since_us = WallClockMicros();
  }
  work_.emplace(io_.get_executor());
  asio::post(io_, [this] { link_.Start(); });
  thread_ = std::thread([this] { io_.run(); });
}

void ViewerLink::Stop() {
  if (!thread_.joinable()) return;
  asio::post(io_, [this] {
    link_.Stop("viewer stopping");
    work_.reset();
    io_.stop();
  });
  thread_.join();
}

wire::Envelope ViewerLink::Hello() const {
  wire::Envelope hello;
  wire::Hello* h = hello.mutable_hello();
  h->set_protocol_version(kProtocolVersion);
  h->set_role(wire::ROLE_VIEWER);
  h->set_session_id(options_.session);
  h->set_token(options_.token);
  h->set_client_name(options_.client_name);
  return hello;
}

void DropOneAlert(std::deque<wire::Alert>* alerts) {
  // The oldest closed one, else the oldest acknowledged, else the oldest: a
  // flapping remote's warnings cannot push an open fall off the screen.
  for (wire::AlertState state : {wire::ALERT_CLOSED, wire::ALERT_ACKNOWLEDGED}) {
    const auto it = std::find_if(alerts->begin(), alerts->end(),
                                 [&](const wire::Alert& a) { return a.state() == state; });
    if (it != alerts->end()) {
      alerts->erase(it);
      return;
    }
  }
  alerts->pop_front();
}

bool ViewerLink::OnDown(const std::string& why) {
  std::lock_guard lock(mutex_);
  if (snapshot_.connected) snapshot_.down_since_us = WallClockMicros();
  snapshot_.connected = false;
  if (!snapshot_.refused) snapshot_.problem = why;
  return !snapshot_.refused;  // a refusal is final
}

void ViewerLink::OnMessage(const wire::Envelope& m) {
  const int64_t now = WallClockMicros();
  switch (m.body_case()) {
    case wire::Envelope::kWelcome: {
      link_.Welcomed();
      {
        std::lock_guard lock(mutex_);
        snapshot_.connected = true;
        snapshot_.problem.clear();
        snapshot_.down_since_us = 0;
        snapshot_.may_acknowledge = m.welcome().may_acknowledge();
        // The server sends the open ones next, with its ids for them: after a
        // reconnect (maybe to another server) the old ids may name others.
        snapshot_.alerts.clear();
      }
      if (options_.replay_recording) {
        // (Again after a reconnect, from where it was.)
        wire::Envelope r;
        wire::ReplayRequest* q = r.mutable_replay_request();
        q->set_recording(options_.replay_recording);
        q->set_speed(options_.replay_speed);
        std::lock_guard lock(mutex_);
        if (snapshot_.replay) q->set_start(snapshot_.replay->time());
        if (FramedSocket* s = link_.socket()) s->Send(r);
      }
      break;
    }
    case wire::Envelope::kReplayStatus: {
      std::lock_guard lock(mutex_);
      snapshot_.replay = m.replay_status();
      if (!m.replay_status().error().empty()) {
        snapshot_.problem = "replay: " + m.replay_status().error();
        snapshot_.refused = true;
      }
      break;
    }
    case wire::Envelope::kSkeleton: {
      Result<SkeletonInfo> sk = SkeletonFromWire(m.skeleton());
      std::lock_guard lock(mutex_);
      if (!sk) {
        snapshot_.problem = "bad skeleton from the server: " + sk.error().message;
        break;
      }
      snapshot_.skeleton = std::make_shared<const SkeletonInfo>(std::move(*sk));
      ++snapshot_.skeleton_version;
      break;
    }
    case wire::Envelope::kPose: {
      std::unique_lock lock(mutex_);
      if (!snapshot_.skeleton) break;
      if (Status v = ValidatePose(m.pose(), *snapshot_.skeleton); !v) {
        snapshot_.problem = v.error().message;
        break;
      }
      snapshot_.pose = m.pose();
      ++snapshot_.poses;
      if (snapshot_.replay) snapshot_.replay->set_time(m.pose().time());
      if (m.pose().source_sent_time_us() > 0) {
        // A viewer left running for days keeps the newest million.
        if (latencies_.size() >= kMaxLatencies) {
          latencies_.erase(latencies_.begin(), latencies_.begin() + kMaxLatencies / 2);
        }
        latencies_.push_back((now - m.pose().source_sent_time_us()) * 1e-3);
      }
      arrivals_.push_back(now);
      while (!arrivals_.empty() && now - arrivals_.front() > 2000000) arrivals_.pop_front();
      snapshot_.pose_rate = arrivals_.size() / 2.0;
      if (snapshot_.poses % 30 == 0) {
        const size_t n = std::min<size_t>(latencies_.size(), 300);
        std::vector<double> recent(latencies_.end() - n, latencies_.end());
        snapshot_.latency_p50_ms = Percentile(recent, 0.5);
        snapshot_.latency_p99_ms = Percentile(recent, 0.99);
      }
      const std::shared_ptr<const SkeletonInfo> skeleton = snapshot_.skeleton;
      lock.unlock();
      if (sink_) sink_(*skeleton, m.pose());
      break;
    }
    case wire::Envelope::kStatus: {
      std::lock_guard lock(mutex_);
      snapshot_.status = m.status();
      break;
    }
    case wire::Envelope::kAlert: {
      std::lock_guard lock(mutex_);
      // A known alert is updated in place (acknowledged, closed).
      auto same = std::find_if(snapshot_.alerts.begin(), snapshot_.alerts.end(),
                               [&](const wire::Alert& a) { return a.id() == m.alert().id(); });
      if (same != snapshot_.alerts.end()) {
        *same = m.alert();
      } else {
        snapshot_.alerts.push_back(m.alert());
        if (snapshot_.alerts.size() > kKeptAlerts) DropOneAlert(&snapshot_.alerts);
      }
      break;
    }
    case wire::Envelope::kHistory: {
      std::lock_guard lock(mutex_);
      snapshot_.history = m.history();
      break;
    }
    case wire::Envelope::kError: {
      // A request refused (not staff, not stored) is shown; the link stays.
      const bool notice =
          m.error().code() == wire::ERROR_FORBIDDEN || m.error().code() == wire::ERROR_STORAGE;
      {
        std::lock_guard lock(mutex_);
        snapshot_.problem = "server: " + m.error().message();
        snapshot_.refused = !notice && m.error().code() != wire::ERROR_SHUTTING_DOWN &&
                            m.error().code() != wire::ERROR_TOO_MANY;
      }
      if (!notice) link_.Drop(m.error().message());
      break;
    }
    default:
      break;
  }
}

void ViewerLink::Send(const wire::Envelope& message) {
  asio::post(io_, [this, message] {
    if (FramedSocket* s = link_.socket()) s->Send(message);
  });
}

LinkSnapshot ViewerLink::Snapshot() const {
  std::lock_guard lock(mutex_);
  return snapshot_;
}

std::vector<double> ViewerLink::Latencies() const {
  std::lock_guard lock(mutex_);
  return latencies_;
}

}  // namespace posewatch
