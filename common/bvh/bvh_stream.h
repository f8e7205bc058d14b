#pragma once
// A BVH file written frame by frame, for takes too long to hold in memory: a
// session's recording runs for hours, at about 70 KB a second. The frame
// count is a fixed-width field (zero-padded, as every reader parses it),
// filled in when the file is finished; until then the file has a temporary
// name beside its own, so nobody finds half of one.

#include <cstdio>
#include <filesystem>
#include <span>
#include <string>

#include "common/skeleton/skeleton.h"
#include "common/util/result.h"

namespace posewatch {

class BvhStream {
 public:
  BvhStream() = default;
  BvhStream(const BvhStream&) = delete;
  BvhStream& operator=(const BvhStream&) = delete;
  ~BvhStream();  // an unfinished file is removed

  // Starts PATH (written as PATH.part until Finish) with SKELETON's hierarchy.
  Status Open(const std::filesystem::path& path, const Skeleton& skeleton, double frame_time);
  // One frame's channel values, written out in blocks.
  Status Append(std::span<const double> values);
  // The rest of the frames and their count, synced; then the file takes PATH.
  Status Finish();
  int64_t frames() const { return frames_; }

 private:
  Status Flush();
  Status Fail(const std::string& what);

  std::FILE* file_ = nullptr;
  std::filesystem::path path_, part_;
  long count_at_ = 0;  // where the frame count's digits are
  int64_t frames_ = 0;
  std::string buffer_;
};

}  // namespace posewatch
