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

constexpr size_t kHeaderBytes = 1 << 20;   // a hierarchy of a few hundred joints is well under
constexpr size_t kBlockBytes = 64 << 10;   // about 10 frames of a humanoid
constexpr size_t kMaxLineBytes = 1 << 20;  // a frame of a thousand joints is a tenth of it

// The whitespace ParseBvhFrameLine skips: a line of only this holds no frame.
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

BvhFrameReader::File& BvhFrameReader::File::operator=(File&& o) noexcept {
  if (this != &o) {
    if (fd >= 0) close(fd);
    fd = std::exchange(o.fd, -1);
  }
  return *this;
}

BvhFrameReader::File::~File() {
  if (fd >= 0) close(fd);
}

Result<BvhFrameReader> BvhFrameReader::Open(const std::filesystem::path& path) {
  BvhFrameReader r;
  r.path_ = path;
  r.file_.fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (r.file_.fd < 0) return Error{path.string() + ": cannot open: " + std::strerror(errno)};
  std::error_code ec;
  r.size_ = std::filesystem::file_size(path, ec);
  if (ec) return Error{path.string() + ": " + ec.message()};
  // The header from as much of the file's start as it takes: read again,
  // twice as long, while what was read may have cut it short.
  std::string head;
  Result<BvhHeader> header = Error{"not read"};
  for (size_t want = kBlockBytes;; want *= 2) {
    if (Status s = ReadAt(r.file_.fd, path, 0, want, &head); !s) return s.error();
    header = ParseBvhHeader(head, path.string());
    if (head.size() < want || (header && header->motion_bytes < head.size())) break;
    if (want >= kHeaderBytes) {
      // Damaged, or cut short by the limit: which, the error's place says.
      const std::string limit = std::to_string(kHeaderBytes >> 20) + " MiB";
      if (!header)
        return Error{header.error().message + " (a header is read from the first " + limit + ")"};
      return Error{path.string() + ": its header is longer than " + limit};
    }
  }
  if (!header) return header.error();
  if (header->motion_bytes > r.size_) return Error{path.string() + ": it grew as it was read"};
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
    return r.Fail(header->frames_line, "Frames: " + std::to_string(declared) +
                                           " is more than the rest of the file holds");
  }
  r.starts_.reserve(static_cast<size_t>(declared));
  // The index: where each line that is not blank starts. Blank lines are
  // counted where there are any, for the line numbers of the frames after.
  int64_t blanks = 0;
  // A frame line at AT; false: one more than the header says.
  const auto add = [&](uint64_t at) {
    if (r.starts_.size() == static_cast<size_t>(declared)) return false;
    if (r.blanks_.empty() ? blanks > 0 : r.blanks_.back().second != blanks)
      r.blanks_.emplace_back(static_cast<int>(r.starts_.size()), blanks);
    r.starts_.push_back(at);
    return true;
  };
  const auto more = [&] {
    return r.Fail(r.motion_line_ + declared + blanks,
                  "more frame lines than 'Frames: " + std::to_string(declared) + "'");
  };
  std::string block;
  bool cut_has_text = false;  // the line the last block ended in
  uint64_t line_at = r.motion_bytes_;
  for (uint64_t at = r.motion_bytes_; at < r.size_; at += block.size()) {
    // Not past the size read: what it grew by since is no frame of it.
    const size_t length = static_cast<size_t>(std::min<uint64_t>(kBlockBytes, r.size_ - at));
    if (Status s = ReadAt(r.file_.fd, path, at, length, &block); !s) return s.error();
    if (block.empty()) break;  // shorter than when its size was read
    for (size_t from = 0;;) {
      const size_t eol = block.find('\n', from);
      const bool text = cut_has_text || !Blank(std::string_view(block).substr(
                                            from, eol == std::string::npos ? eol : eol - from));
      if (eol == std::string::npos) {
        cut_has_text = text;
        break;
      }
      cut_has_text = false;
      if (!text) {
        ++blanks;
      } else if (!add(line_at)) {
        return more();
      }
      from = eol + 1;
      line_at = at + from;
    }
  }
  if (cut_has_text && !add(line_at)) return more();  // a last line without its '\n'
  if (r.starts_.size() != static_cast<size_t>(declared)) {
    return r.Fail(r.motion_line_ + static_cast<int>(r.starts_.size()) + blanks,
                  "file ends after " + std::to_string(r.starts_.size()) +
                      " frame lines, 'Frames:' says " + std::to_string(declared));
  }
  return r;
}

Status BvhFrameReader::Read(int f, std::span<double> values) {
  if (f < 0 || f >= frame_count()) {
    return Error{path_.string() + ": no frame " + std::to_string(f) + " (it has " +
                 std::to_string(frame_count()) + ")"};
  }
  // Its bytes run to the next frame's, blank lines included; its line is
  // all that is read of them, and a line that long is no frame.
  const uint64_t at = starts_[static_cast<size_t>(f)];
  const uint64_t end = std::min<uint64_t>(
      static_cast<size_t>(f) + 1 < starts_.size() ? starts_[f + 1] : size_, at + kMaxLineBytes);
  if (at < block_at_ || end > block_at_ + block_.size()) {
    // Read ahead from this frame on: played in order, a block serves several.
    const size_t length = static_cast<size_t>(std::max<uint64_t>(end - at, kBlockBytes));
    if (Status s = ReadAt(file_.fd, path_, at, length, &block_); !s) return s;
    block_at_ = at;
    if (end > block_at_ + block_.size())
      return Fail(LineOf(f), "the file is shorter than when opened");
  }
  std::string_view line(block_.data() + (at - block_at_), static_cast<size_t>(end - at));
  const size_t eol = line.find('\n');
  if (eol == std::string_view::npos && end == at + kMaxLineBytes)
    return Fail(LineOf(f), "frame " + std::to_string(f) + "'s line is longer than 1 MiB");
  line = line.substr(0, eol);
  Result<size_t> count = ParseBvhFrameLine(line, values);
  if (!count) return Fail(LineOf(f), count.error().message);
  if (*count != values.size()) {
    return Fail(LineOf(f), "frame " + std::to_string(f) + " has " + std::to_string(*count) +
                               " values, the hierarchy declares " + std::to_string(values.size()) +
                               " channels");
  }
  return {};
}

int64_t BvhFrameReader::LineOf(int f) const {
  // The blank lines before F: those counted at the last frame, at or before F, after some.
  const auto after = std::upper_bound(blanks_.begin(), blanks_.end(), f,
                                      [](int frame, const auto& b) { return frame < b.first; });
  return motion_line_ + f + (after == blanks_.begin() ? 0 : std::prev(after)->second);
}

Error BvhFrameReader::Fail(int64_t line, const std::string& what) const {
  return Error{path_.string() + ":" + std::to_string(line) + ": " + what};
}

}  // namespace posewatch
