#pragma once
// Length-prefixed framing of Envelopes: a 4-byte big-endian length, then the
// serialised message. The decoder never trusts a length it has not checked
// against kMaxFrameBytes, so a hostile prefix cannot make it allocate.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "common/util/result.h"
#include "proto/posewatch.pb.h"

namespace posewatch {

inline constexpr uint32_t kProtocolVersion = 1;
inline constexpr size_t kFrameHeaderBytes = 4;
inline constexpr size_t kMaxFrameBytes = 1 << 20;

// The length a frame header announces (FOUR bytes, big-endian).
inline uint32_t FrameLength(const char* four) {
  uint32_t size = 0;
  for (size_t i = 0; i < kFrameHeaderBytes; ++i) size = (size << 8) | static_cast<uint8_t>(four[i]);
  return size;
}

// Appends MESSAGE, framed, to OUT. A message over kMaxFrameBytes is a bug of
// the sender and an error.
Status AppendFrame(const google::protobuf::MessageLite& message, std::string* out);

// Incremental decoder for one connection. Feed bytes as they arrive, then
// call Next until it returns false. After an error the stream is unusable.
class FrameDecoder {
 public:
  // Frames longer than MAX_FRAME are refused before they are buffered: a
  // server keeps it small until the peer has said who it is.
  void set_max_frame(size_t max_frame) { max_frame_ = std::min(max_frame, kMaxFrameBytes); }
  size_t max_frame() const { return max_frame_; }

  void Feed(std::span<const uint8_t> bytes);
  void Feed(std::string_view bytes) {
    Feed({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()});
  }

  // True and OUT set when a whole frame was decoded; false when more bytes
  // are needed; an error for an oversized, unparsable or empty frame.
  Result<bool> Next(wire::Envelope* out);

  size_t buffered() const { return buffer_.size() - consumed_; }

 private:
  std::string buffer_;
  size_t consumed_ = 0;
  size_t max_frame_ = kMaxFrameBytes;
};

// Decodes one frame's payload into MESSAGE: used for records of log files,
// which share the framing. Returns false when BYTES do not parse.
bool ParsePayload(std::string_view bytes, google::protobuf::MessageLite* message);

}  // namespace posewatch
