#pragma once
// A BVH file read a frame at a time: a session's recording, played back to a
// viewer, runs for hours (about 250 MB an hour), which is not to be read
// whole or held. Opening it parses the header and indexes the frame lines
// (8 bytes a frame); each frame is read and parsed when asked for, through
// a read-ahead block. Errors name the file and the line.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "common/skeleton/skeleton.h"
#include "common/util/result.h"

namespace posewatch {

class BvhFrameReader {
 public:
  // Reads PATH's header (within its first MiB) and indexes its frame lines:
  // as many as its "Frames:" says, or an error.
  static Result<BvhFrameReader> Open(const std::filesystem::path& path);

  const Skeleton& skeleton() const { return skeleton_; }
  int frame_count() const { return static_cast<int>(starts_.size()); }
  double frame_time() const { return frame_time_; }
  // Frame F's channel values into VALUES (skeleton().channel_count of them).
  Status Read(int f, std::span<double> values);

 private:
  BvhFrameReader() = default;
  struct File {  // closed with the reader; moved with it
    int fd = -1;
    File() = default;
    File(File&& o) noexcept : fd(std::exchange(o.fd, -1)) {}
    File& operator=(File&& o) noexcept;
    ~File();
  };
  int64_t LineOf(int f) const;  // frame F's line number
  Error Fail(int64_t line, const std::string& what) const;

  File file_;
  std::filesystem::path path_;
  Skeleton skeleton_;
  double frame_time_ = 0;
  uint64_t motion_bytes_ = 0, size_ = 0;
  int motion_line_ = 0;
  std::vector<uint64_t> starts_;  // each frame line's first byte
  // (frame, blank lines before it) where that count changes: rare.
  std::vector<std::pair<int, int64_t>> blanks_;
  std::string block_;  // read ahead, from block_at_
  uint64_t block_at_ = 0;
};

}  // namespace posewatch
