#include "common/bvh/bvh_stream.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "common/bvh/bvh_writer.h"
#include "common/util/file_io.h"

namespace posewatch {
namespace {

constexpr int kCountDigits = 10;          // more than the reader's limit of frames
constexpr size_t kBlockBytes = 64 << 10;  // written out at this size

}  // namespace

BvhStream::~BvhStream() {
  if (file_ == nullptr) return;
  std::fclose(file_);
  std::error_code ec;
  std::filesystem::remove(part_, ec);
}

Status BvhStream::Fail(const std::string& what) {
  const std::string reason = std::strerror(errno);
  if (file_ != nullptr) std::fclose(file_);
  file_ = nullptr;
  std::error_code ec;
  std::filesystem::remove(part_, ec);
  return Error{part_.string() + ": " + what + ": " + reason};
}

Status BvhStream::Open(const std::filesystem::path& path, const Skeleton& skeleton,
                       double frame_time) {
  if (file_ != nullptr) return Error{part_.string() + ": already open"};
  path_ = path;
  part_ = path.string() + ".part";
  frames_ = 0;
  file_ = std::fopen(part_.c_str(), "wbx");  // not another's: a leftover is removed first
  if (file_ == nullptr && errno == EEXIST) {
    std::error_code ec;
    std::filesystem::remove(part_, ec);
    file_ = std::fopen(part_.c_str(), "wbx");
  }
  if (file_ == nullptr) return Fail("cannot create");
  buffer_ = FormatBvhHierarchy(skeleton) + "MOTION\nFrames: ";
  count_at_ = static_cast<long>(buffer_.size());
  buffer_ += std::string(kCountDigits, '0') + "\nFrame Time: ";
  AppendBvhNumber(frame_time, &buffer_);
  buffer_ += '\n';
  return Flush();
}

Status BvhStream::Flush() {
  if (!buffer_.empty() && std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size()) {
    return Fail("write failed");
  }
  buffer_.clear();
  return {};
}

Status BvhStream::Append(std::span<const double> values) {
  if (file_ == nullptr) return Error{part_.string() + ": not open"};
  AppendBvhFrame(values, &buffer_);
  ++frames_;
  return buffer_.size() >= kBlockBytes ? Flush() : Status{};
}

Status BvhStream::Finish() {
  if (file_ == nullptr) return Error{part_.string() + ": not open"};
  if (Status s = Flush(); !s) return s;
  char digits[kCountDigits + 1];
  std::snprintf(digits, sizeof digits, "%0*lld", kCountDigits, static_cast<long long>(frames_));
  if (std::fseek(file_, count_at_, SEEK_SET) != 0 ||
      std::fwrite(digits, 1, kCountDigits, file_) != kCountDigits) {
    return Fail("cannot write the frame count");
  }
  if (std::fflush(file_) != 0 || ::fsync(fileno(file_)) != 0) return Fail("sync failed");
  if (std::fclose(file_) != 0) {
    file_ = nullptr;
    return Fail("close failed");
  }
  file_ = nullptr;
  if (std::rename(part_.c_str(), path_.c_str()) != 0) return Fail("cannot rename");
  return SyncFile(path_.parent_path());
}

}  // namespace posewatch
