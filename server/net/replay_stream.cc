#include "server/net/replay_stream.h"

#include <algorithm>
#include <cmath>

#include "common/motion/pose_track.h"
#include "proto/wire_convert.h"

namespace posewatch {

ReplayStream::ReplayStream(asio::io_context& io, std::shared_ptr<FramedSocket> socket,
                           int64_t recording, BvhFrameReader frames, double metres_per_unit)
    : timer_(io),
      socket_(std::move(socket)),
      recording_(recording),
      frames_(std::move(frames)),
      metres_per_unit_(metres_per_unit),
      values_(static_cast<size_t>(frames_.skeleton().channel_count)),
      rotations_(frames_.skeleton().joints.size()),
      translations_(frames_.skeleton().joints.size()) {}

void ReplayStream::Control(const wire::ReplayRequest& r) {
  const double wanted = r.start() * rate();  // a viewer's number: NaN is the start
  frame_ = static_cast<int>(std::lround(
      std::isnan(wanted) ? 0.0 : std::clamp(wanted, 0.0, double(frames_.frame_count()))));
  speed_ = std::clamp(r.speed() > 0 ? r.speed() : 1.0, 1.0 / 16, 16.0);
  paused_ = r.paused();
  timer_.cancel();
  SendStatus();
  if (!paused_) Schedule();
}

void ReplayStream::Stop() {
  timer_.cancel();
}

void ReplayStream::SendStatus(const std::string& error) {
  wire::Envelope e;
  wire::ReplayStatus* s = e.mutable_replay_status();
  s->set_recording(recording_);
  if (!error.empty()) s->set_error(error);
  s->set_time(frame_ / rate());
  s->set_duration(duration());
  s->set_speed(speed_);
  s->set_paused(paused_);
  socket_->Send(e);
}

void ReplayStream::Schedule() {
  // A file's frame time is what it says: a minute a frame at the most here.
  const double us = std::min(1e6 / (rate() * speed_), 60e6);
  timer_.expires_after(std::chrono::microseconds(static_cast<int64_t>(us)));
  timer_.async_wait([self = shared_from_this()](std::error_code ec) {
    if (ec || !self->socket_->open() || self->paused_) return;
    if (self->frame_ >= self->frames_.frame_count()) {
      self->paused_ = true;  // the end: stay on the last pose
      self->SendStatus();
      return;
    }
    const int f = self->frame_;
    if (Status s = self->frames_.Read(f, self->values_); !s) {
      self->paused_ = true;  // the recording is damaged here: what came before was shown
      self->SendStatus(s.error().message);
      return;
    }
    ++self->frame_;
    FromChannels(self->frames_.skeleton(), self->values_, self->rotations_, self->translations_);
    wire::Envelope e;
    wire::PoseFrame* p = e.mutable_pose();
    p->set_sequence(++self->sequence_);
    p->set_time(f / self->rate());
    PoseToWire(self->translations_[0] * self->metres_per_unit_, self->rotations_, p);
    self->socket_->Send(e, /*droppable=*/true);
    if (self->frame_ >= self->frames_.frame_count()) {
      self->paused_ = true;
      self->SendStatus();
      return;
    }
    self->Schedule();
  });
}

}  // namespace posewatch
