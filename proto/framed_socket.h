#pragma once
// One connection speaking the framed protocol (Asio's chat example: a read
// loop, a write queue with one write in flight), over plain TCP or TLS
// (proto/byte_stream.h): the handshake comes first, and nothing is read or
// written before it is done. Used by the server for every peer and by the
// capture node and the viewer for their link. All calls happen on the
// socket's io_context thread.
//
// The queue is bounded: messages sent as droppable (pose frames) are
// discarded oldest first when the peer falls behind, so a slow viewer loses
// old poses and never grows the server's memory; a queue full of
// non-droppable messages closes the connection.

#include <deque>
#include <functional>
#include <memory>
#include <string>

#include <asio.hpp>

#include "proto/byte_stream.h"
#include "proto/framing.h"

namespace posewatch {

class FramedSocket : public std::enable_shared_from_this<FramedSocket> {
 public:
  using MessageHandler = std::function<void(const wire::Envelope&)>;
  using CloseHandler = std::function<void(const std::string& reason)>;

  FramedSocket(std::unique_ptr<ByteStream> stream, size_t max_queued);

  // Shakes hands, then reads; ON_MESSAGE gets every decoded message,
  // ON_CLOSE the reason once when the connection ends (peer gone, garbage,
  // a failed handshake, Close()). Sends before then wait in the queue.
  void Start(MessageHandler on_message, CloseHandler on_close);
  void Send(const wire::Envelope& message, bool droppable = false);
  // The same for a frame already encoded (AppendFrame), shared by many
  // sockets: a broadcast serialises once.
  void SendEncoded(std::shared_ptr<const std::string> frame, bool droppable);
  // Sends ERROR (when set) and closes once it is written.
  void CloseWith(const wire::Envelope* last, const std::string& reason);
  void Close(const std::string& reason);

  // Backpressure: stop taking messages (TCP then holds the peer back) until
  // ResumeReading. Messages already buffered wait too.
  void PauseReading() { paused_ = true; }
  void ResumeReading();
  bool paused() const { return paused_; }
  // The largest frame this connection accepts from now on.
  void set_max_frame(size_t bytes) { decoder_.set_max_frame(bytes); }

  bool open() const { return !closed_; }
  // Closed once its last message is written (CloseWith): on its way out.
  bool closing() const { return close_after_write_ && !closed_; }
  size_t queued() const { return queue_.size(); }
  uint64_t dropped() const { return dropped_; }
  // Seconds spent decoding received messages (the steady clock's).
  double decode_seconds() const { return decode_seconds_; }
  std::string peer() const { return peer_; }

 private:
  struct Pending {
    std::shared_ptr<const std::string> bytes;
    bool droppable;
  };
  void Read();
  // Hands buffered messages on while not paused, then reads more.
  void Deliver();
  void Write();

  std::unique_ptr<ByteStream> stream_;
  size_t max_queued_;
  std::string peer_;
  FrameDecoder decoder_;
  std::array<uint8_t, 16384> read_buffer_;
  double decode_seconds_ = 0;
  std::deque<Pending> queue_;
  size_t in_flight_ = 0;  // the messages at the queue's front being written
  std::string gather_;    // several of them, as one write
  bool ready_ = false;    // the handshake is done
  bool writing_ = false;
  bool reading_ = false;  // a read is in flight
  bool paused_ = false;
  bool closed_ = false;
  bool close_after_write_ = false;
  std::string close_reason_;
  uint64_t dropped_ = 0;
  MessageHandler on_message_;
  CloseHandler on_close_;
};

// "HOST:PORT" -> endpoint pieces; an error names what is wrong.
struct HostPort {
  std::string host;
  std::string port;
};
Result<HostPort> ParseHostPort(const std::string& text);

}  // namespace posewatch
