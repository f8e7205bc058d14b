#include "proto/framing.h"

namespace posewatch {

Status AppendFrame(const google::protobuf::MessageLite& message, std::string* out) {
  const size_t size = message.ByteSizeLong();
  if (size > kMaxFrameBytes) {
    return Error{"message of " + std::to_string(size) + " bytes exceeds the frame limit of " +
                 std::to_string(kMaxFrameBytes)};
  }
  const size_t at = out->size();
  out->resize(at + kFrameHeaderBytes);
  for (size_t i = 0; i < kFrameHeaderBytes; ++i) {
    (*out)[at + i] = static_cast<char>((size >> (8 * (kFrameHeaderBytes - 1 - i))) & 0xFF);
  }
  if (!message.AppendToString(out)) return Error{"could not serialise a message"};
  return {};
}

void FrameDecoder::Feed(std::span<const uint8_t> bytes) {
  // Drop what was consumed before growing, so a long stream keeps a small buffer.
  if (consumed_ > 0 && consumed_ >= buffer_.size() / 2) {
    buffer_.erase(0, consumed_);
    consumed_ = 0;
  }
  buffer_.append(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

Result<bool> FrameDecoder::Next(wire::Envelope* out) {
  if (buffered() < kFrameHeaderBytes) return false;
  const uint32_t size = FrameLength(buffer_.data() + consumed_);
  if (size > max_frame_) {
    return Error{"frame of " + std::to_string(size) + " bytes exceeds the limit of " +
                 std::to_string(max_frame_)};
  }
  if (size == 0) return Error{"empty frame"};
  if (buffered() < kFrameHeaderBytes + size) return false;
  const std::string_view payload(buffer_.data() + consumed_ + kFrameHeaderBytes, size);
  if (!ParsePayload(payload, out)) return Error{"malformed message"};
  if (out->body_case() == wire::Envelope::BODY_NOT_SET) return Error{"message of unknown type"};
  consumed_ += kFrameHeaderBytes + size;
  return true;
}

bool ParsePayload(std::string_view bytes, google::protobuf::MessageLite* message) {
  return message->ParseFromArray(bytes.data(), static_cast<int>(bytes.size()));
}

}  // namespace posewatch
