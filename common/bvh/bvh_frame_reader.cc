#include "common/bvh/bvh_frame_reader.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

#include "common/bvh/bvh_reader.h"

namespace posewatch {
namespace {

constexpr size_t kHeaderBytes = 1 << 20;  // a hierarchy of a few hundred joints is well under
constexpr size_t kBlockBytes = 64 << 10;  // about 10 frames of a humanoid

bool Blank(std::string_view line) {
  return line.find_first_not_of(" \t\r\f\v") == std::string_view::npos;
}

// Reads LENGTH bytes at AT (fewer at the end of the file) into OUT.
Status ReadAt(int fd, const std::filesystem::path& path, uint64_t at, size_t length,
              std::string* out) {
  out->resize(length);
  size_t got = 0;
  while (got < length) {
    const ssize_t n = pread(fd, out->data() + got, length - got, static_cast<off_t>(at + got));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return Error{path.string() + ": cannot read: " + std::strerror(errno)};
    if (n == 0) break;
    got += static_cast<size_t>(n);
  }
  out->resize(got);
  return {};
}

}  // namespace

BvhFrameReader::BvhFrameReader(BvhFrameReader&& o) noexcept {
  *this = std::move(o);
}

BvhFrameReader& BvhFrameReader::operator=(BvhFrameReader&& o) noexcept {
  if (this == &o) return *this;
  if (fd_ >= 0) close(fd_);
  fd_ = std::exchange(o.fd_, -1);
  path_ = std::move(o.path_);
  skeleton_ = std::move(o.skeleton_);
  frame_time_ = o.frame_time_;
  motion_bytes_ = o.motion_bytes_;
  size_ = o.size_;
  motion_line_ = o.motion_line_;
  starts_ = std::move(o.starts_);
  block_ = std::move(o.block_);
  block_at_ = o.block_at_;
  return *this;
}

BvhFrameReader::~BvhFrameReader() {
  if (fd_ >= 0) close(fd_);
}

Result<BvhFrameReader> BvhFrameReader::Open(const std::filesystem::path& path) {
  BvhFrameReader r;
  r.path_ = path;
  r.fd_ = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (r.fd_ < 0) return Error{path.string() + ": cannot open: " + std::strerror(errno)};
  std::error_code ec;
  r.size_ = std::filesystem::file_size(path, ec);
  if (ec) return Error{path.string() + ": " + ec.message()};
  std::string head;
  if (Status s = ReadAt(r.fd_, path, 0, kHeaderBytes, &head); !s) return s.error();
  Result<BvhHeader> header = ParseBvhHeader(head, path.string());
  if (!header) return header.error();
  if (header->motion_bytes >= head.size() && head.size() == kHeaderBytes) {
    return Error{path.string() + ": its header is longer than " +
                 std::to_string(kHeaderBytes >> 20) + " MiB"};
  }
  r.skeleton_ = std::move(header->take.skeleton);
  r.frame_time_ = header->take.frame_time;
  r.motion_bytes_ = header->motion_bytes;
  r.motion_line_ = header->motion_line;
  const int declared = header->take.frame_count;
  // Every value takes at least two bytes: a count the file cannot hold is
  // refused before the index is sized for it.
  const uint64_t least = static_cast<uint64_t>(declared) *
                         static_cast<uint64_t>(std::max(r.skeleton_.channel_count, 1)) * 2;
  if (least > r.size_ - r.motion_bytes_ + 2) {
    return r.Fail(r.motion_bytes_, "Frames: " + std::to_string(declared) +
                                       " is more than the rest of the file holds");
  }
  r.starts_.reserve(static_cast<size_t>(declared));
  // The index: where each line that is not blank starts.
  std::string block;
  std::string carry;  // the start of a line the last block cut
  uint64_t line_at = r.motion_bytes_;
  for (uint64_t at = r.motion_bytes_; at < r.size_; at += block.size()) {
    if (Status s = ReadAt(r.fd_, path, at, kBlockBytes, &block); !s) return s.error();
    if (block.empty()) break;  // shorter than when its size was read
    size_t from = 0;
    for (;;) {
      const size_t eol = block.find('\n', from);
      const std::string_view piece(block.data() + from,
                                   (eol == std::string::npos ? block.size() : eol) - from);
      if (eol == std::string::npos) {
        carry += piece;
        break;
      }
      if (!Blank(carry) || !Blank(piece)) {
        if (r.starts_.size() == static_cast<size_t>(declared)) {
          return r.Fail(line_at,
                        "more frame lines than 'Frames: " + std::to_string(declared) + "'");
        }
        r.starts_.push_back(line_at);
      }
      carry.clear();
      from = eol + 1;
      line_at = at + from;
    }
  }
  if (!Blank(carry)) {
    if (r.starts_.size() == static_cast<size_t>(declared)) {
      return r.Fail(line_at, "more frame lines than 'Frames: " + std::to_string(declared) + "'");
    }
    r.starts_.push_back(line_at);
  }
  if (r.starts_.size() != static_cast<size_t>(declared)) {
    return r.Fail(r.size_, "file ends after " + std::to_string(r.starts_.size()) +
                               " frame lines, 'Frames:' says " + std::to_string(declared));
  }
  return r;
}

Status BvhFrameReader::Read(int f, std::span<double> values) {
  if (f < 0 || f >= frame_count()) {
    return Error{path_.string() + ": no frame " + std::to_string(f) + " (it has " +
                 std::to_string(frame_count()) + ")"};
  }
  const uint64_t at = starts_[static_cast<size_t>(f)];
  const uint64_t end = static_cast<size_t>(f) + 1 < starts_.size() ? starts_[f + 1] : size_;
  if (at < block_at_ || end > block_at_ + block_.size()) {
    // Read ahead from this frame on: played in order, a block serves several.
    const size_t length = static_cast<size_t>(std::max<uint64_t>(end - at, kBlockBytes));
    if (Status s = ReadAt(fd_, path_, at, length, &block_); !s) return s;
    block_at_ = at;
    if (end > block_at_ + block_.size()) return Fail(at, "the file is shorter than when opened");
  }
  std::string_view line(block_.data() + (at - block_at_), static_cast<size_t>(end - at));
  line = line.substr(0, line.find('\n'));
  Result<size_t> count = ParseBvhFrameLine(line, values);
  if (!count) return Fail(at, count.error().message);
  if (*count != values.size()) {
    return Fail(at, "frame " + std::to_string(f) + " has " + std::to_string(*count) +
                        " values, the hierarchy declares " + std::to_string(values.size()) +
                        " channels");
  }
  return {};
}

Error BvhFrameReader::Fail(uint64_t at, const std::string& what) const {
  // The line's number, counted only when there is an error to name.
  int line = motion_line_;
  std::string block;
  for (uint64_t from = motion_bytes_; from < at; from += block.size()) {
    if (!ReadAt(fd_, path_, from, static_cast<size_t>(std::min<uint64_t>(at - from, kBlockBytes)),
                &block) ||
        block.empty()) {
      break;
    }
    line += static_cast<int>(std::count(block.begin(), block.end(), '\n'));
  }
  return Error{path_.string() + ":" + std::to_string(line) + ": " + what};
}

}  // namespace posewatch
