#include "server/net/replay_stream.h"

#include <algorithm>
#include <cmath>

#include "proto/wire_convert.h"

namespace posewatch {

ReplayStream::ReplayStream(asio::io_context& io, std::shared_ptr<FramedSocket> socket,
                           int64_t recording, PoseTrack track, double metres_per_unit)
    : timer_(io),
      socket_(std::move(socket)),
      recording_(recording),
      track_(std::move(track)),
      metres_per_unit_(metres_per_unit) {}

void ReplayStream::Control(const wire::ReplayRequest& r) {
  frame_ = std::clamp(static_cast<int>(std::lround(r.start() * track_.frame_rate)), 0,
                      track_.frame_count);
  speed_ = std::clamp(r.speed() > 0 ? r.speed() : 1.0, 1.0 / 16, 16.0);
  paused_ = r.paused();
  timer_.cancel();
  SendStatus();
  if (!paused_) Schedule();
}

void ReplayStream::Stop() {
  timer_.cancel();
}

void ReplayStream::SendStatus() {
  wire::Envelope e;
  wire::ReplayStatus* s = e.mutable_replay_status();
  s->set_recording(recording_);
  s->set_time(frame_ / track_.frame_rate);
  s->set_duration(duration());
  s->set_speed(speed_);
  s->set_paused(paused_);
  socket_->Send(e);
}

void ReplayStream::Schedule() {
  timer_.expires_after(
      std::chrono::microseconds(static_cast<int64_t>(1e6 / (track_.frame_rate * speed_))));
  timer_.async_wait([self = shared_from_this()](std::error_code ec) {
    if (ec || !self->socket_->open() || self->paused_) return;
    if (self->frame_ >= self->track_.frame_count) {
      self->paused_ = true;  // the end: stay on the last pose
      self->SendStatus();
      return;
    }
    const int f = self->frame_++;
    wire::Envelope e;
    wire::PoseFrame* p = e.mutable_pose();
    p->set_sequence(++self->sequence_);
    p->set_time(f / self->track_.frame_rate);
    PoseToWire(self->track_.Translations(f)[0] * self->metres_per_unit_, self->track_.Rotations(f),
               p);
    self->socket_->Send(e, /*droppable=*/true);
    if (self->frame_ >= self->track_.frame_count) {
      self->paused_ = true;
      self->SendStatus();
      return;
    }
    self->Schedule();
  });
}

}  // namespace posewatch
