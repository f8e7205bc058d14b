#include "proto/framed_socket.h"

#include <algorithm>
#include <chrono>

namespace posewatch {

FramedSocket::FramedSocket(std::unique_ptr<ByteStream> stream, size_t max_queued)
    : stream_(std::move(stream)), max_queued_(max_queued) {
  std::error_code ec;
  const auto remote = stream_->tcp().remote_endpoint(ec);
  peer_ = ec ? "unknown peer" : remote.address().to_string() + ":" + std::to_string(remote.port());
  stream_->tcp().set_option(asio::ip::tcp::no_delay(true), ec);
}

void FramedSocket::Start(MessageHandler on_message, CloseHandler on_close) {
  on_message_ = std::move(on_message);
  on_close_ = std::move(on_close);
  stream_->AsyncHandshake([self = shared_from_this()](std::error_code ec) {
    if (self->closed_) return;
    if (ec) return self->Close("TLS handshake failed: " + ec.message());
    self->ready_ = true;
    if (!self->queue_.empty() && !self->writing_) self->Write();
    self->Read();
  });
}

void FramedSocket::Read() {
  reading_ = true;
  stream_->AsyncReadSome(
      asio::buffer(read_buffer_), [self = shared_from_this()](std::error_code ec, size_t n) {
        self->reading_ = false;
        if (self->closed_) return;
        if (ec) {
          self->Close(ec == asio::error::eof ? "peer closed the connection" : ec.message());
          return;
        }
        self->decoder_.Feed(std::span<const uint8_t>(self->read_buffer_.data(), n));
        self->Deliver();
      });
}

void FramedSocket::Deliver() {
  wire::Envelope message;
  // Nothing is handed on once the connection is being closed (CloseWith):
  // a refused peer's buffered messages are not acted upon.
  while (!paused_ && !closed_ && !close_after_write_) {
    const auto start = std::chrono::steady_clock::now();
    Result<bool> next = decoder_.Next(&message);
    decode_seconds_ +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!next) {
      wire::Envelope error;
      error.mutable_error()->set_code(wire::ERROR_MALFORMED);
      error.mutable_error()->set_message(next.error().message);
      CloseWith(&error, "bad frame: " + next.error().message);
      return;
    }
    if (!*next) {
      Read();
      return;
    }
    on_message_(message);
  }
}

void FramedSocket::ResumeReading() {
  if (!paused_) return;
  paused_ = false;
  if (closed_ || reading_) return;
  asio::post(stream_->tcp().get_executor(), [self = shared_from_this()] {
    if (!self->closed_ && !self->reading_ && !self->paused_) self->Deliver();
  });
}

void FramedSocket::Send(const wire::Envelope& message, bool droppable) {
  if (closed_ || close_after_write_) return;
  auto bytes = std::make_shared<std::string>();
  if (Status s = AppendFrame(message, bytes.get()); !s) {
    Close("cannot send: " + s.error().message);
    return;
  }
  SendEncoded(std::move(bytes), droppable);
}

void FramedSocket::SendEncoded(std::shared_ptr<const std::string> frame, bool droppable) {
  if (closed_ || close_after_write_) return;
  Pending p{std::move(frame), droppable};
  if (queue_.size() >= max_queued_) {
    // Drop the oldest droppable message that is not being written.
    auto it = queue_.begin() + static_cast<std::ptrdiff_t>(writing_ ? in_flight_ : 0);
    while (it != queue_.end() && !it->droppable) ++it;
    if (it != queue_.end()) {
      queue_.erase(it);
      ++dropped_;
    } else if (droppable) {
      ++dropped_;
      return;
    } else {
      Close("peer does not read: send queue full");
      return;
    }
  }
  queue_.push_back(std::move(p));
  if (!writing_ && ready_) Write();
}

void FramedSocket::Write() {
  writing_ = true;
  // What waits goes out in one write (one syscall, and over TLS one record
  // per 16 KiB rather than one per message); a lone message is not copied.
  // At most a quarter of the queue: what is being written cannot be dropped,
  // and a stalled peer must still have room to lose old poses in.
  constexpr size_t kMaxWriteBytes = 64 * 1024;
  const size_t max_messages = std::max<size_t>(1, max_queued_ / 4);
  size_t n = 1, bytes = queue_.front().bytes->size();
  while (n < queue_.size() && n < max_messages &&
         bytes + queue_[n].bytes->size() <= kMaxWriteBytes) {
    bytes += queue_[n++].bytes->size();
  }
  in_flight_ = n;
  asio::const_buffer out = asio::buffer(*queue_.front().bytes);
  if (n > 1) {
    gather_.clear();
    for (size_t i = 0; i < n; ++i) gather_ += *queue_[i].bytes;
    out = asio::buffer(gather_);
  }
  stream_->AsyncWrite(out, [self = shared_from_this()](std::error_code ec, size_t) {
    self->writing_ = false;
    if (self->closed_) return;
    if (ec) {
      self->Close(ec.message());
      return;
    }
    self->queue_.erase(self->queue_.begin(), self->queue_.begin() + self->in_flight_);
    self->in_flight_ = 0;
    if (!self->queue_.empty()) {
      self->Write();
    } else if (self->close_after_write_) {
      self->Close(self->close_reason_);
    }
  });
}

void FramedSocket::CloseWith(const wire::Envelope* last, const std::string& reason) {
  if (closed_) return;
  if (last) Send(*last);
  close_after_write_ = true;
  close_reason_ = reason;
  if (!writing_) Close(reason);
}

void FramedSocket::Close(const std::string& reason) {
  if (closed_) return;
  closed_ = true;
  stream_->Close();
  queue_.clear();
  if (on_close_) {
    CloseHandler handler = std::move(on_close_);
    handler(reason);
  }
  on_message_ = nullptr;
}

Result<HostPort> ParseHostPort(const std::string& text) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) {
    return Error{"'" + text + "': expected HOST:PORT"};
  }
  HostPort hp{text.substr(0, colon), text.substr(colon + 1)};
  for (char c : hp.port) {
    if (c < '0' || c > '9') return Error{"'" + text + "': the port must be a number"};
  }
  return hp;
}

}  // namespace posewatch
