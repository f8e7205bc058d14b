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
#include <vector>

#include "common/skeleton/skeleton.h"
#include "common/util/result.h"

namespace posewatch {

class BvhFrameReader {
 public:
  BvhFrameReader(BvhFrameReader&&) noexcept;
  BvhFrameReader& operator=(BvhFrameReader&&) noexcept;
  ~BvhFrameReader();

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
  Error Fail(uint64_t at, const std::string& what) const;  // names the line at byte AT

  int fd_ = -1;
  std::filesystem::path path_;
  Skeleton skeleton_;
  double frame_time_ = 0;
  uint64_t motion_bytes_ = 0, size_ = 0;
  int motion_line_ = 0;
  std::vector<uint64_t> starts_;  // each frame line's first byte
  std::string block_;             // read ahead, from block_at_
  uint64_t block_at_ = 0;
};

}  // namespace posewatch
