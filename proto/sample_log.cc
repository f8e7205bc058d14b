#include "proto/sample_log.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "common/util/file_io.h"
#include "proto/framing.h"

namespace posewatch {
namespace {

std::string Header() {
  std::string h(kSampleLogMagic, sizeof(kSampleLogMagic));
  for (int i = 3; i >= 0; --i)
    h.push_back(static_cast<char>((kSampleLogVersion >> (8 * i)) & 0xFF));
  return h;
}

Error IoError(const std::filesystem::path& path, const char* what) {
  return Error{path.string() + ": " + what + ": " + std::strerror(errno)};
}

}  // namespace

SampleLogWriter::~SampleLogWriter() {
  Close();
}

Status SampleLogWriter::Open(const std::filesystem::path& path, bool truncate) {
  Close();
  std::error_code ec;
  if (!truncate && std::filesystem::exists(path, ec)) {
    Result<SampleLog> read = ReadSampleLog(path);
    if (!read) return read.error();
    return Continue(path, *read);
  }
  path_ = path;
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) return IoError(path, "cannot open");
  const std::string h = Header();
  if (std::fwrite(h.data(), 1, h.size(), file_) != h.size() || std::fflush(file_) != 0) {
    Status s = IoError(path, "cannot write the header");
    Close();
    return s;
  }
  good_size_ = synced_size_ = static_cast<long>(h.size());
  return {};
}

Status SampleLogWriter::Continue(const std::filesystem::path& path, const SampleLog& read) {
  Close();
  path_ = path;
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  // Anything else (appended since, or cut) would be lost or misread.
  if (ec || size != read.file_bytes || read.good_bytes < Header().size() ||
      read.good_bytes > size) {
    return Error{
        path.string() + ": not the log that was read (" +
        (ec ? ec.message()
            : std::to_string(size) + " bytes, " + std::to_string(read.file_bytes) + " when read)")};
  }
  file_ = std::fopen(path.c_str(), "r+b");
  if (!file_) return IoError(path, "cannot open");
  // Append after the last whole record: a torn tail is overwritten.
  good_size_ = synced_size_ = static_cast<long>(read.good_bytes);
  if (std::fseek(file_, good_size_, SEEK_SET) != 0 || ftruncate(fileno(file_), good_size_) != 0) {
    Status s = IoError(path, "cannot drop a torn last record");
    Close();
    return s;
  }
  return {};
}

Status SampleLogWriter::Append(const wire::SampleBatch& batch) {
  if (!file_) return Error{"sample log is not open"};
  buffer_.clear();
  if (Status s = AppendFrame(batch, &buffer_); !s) return s;
  if (std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size() ||
      std::fflush(file_) != 0) {
    const Error e = IoError(path_, "cannot append a record");
    // Leave the file ending at the last whole record.
    std::clearerr(file_);
    if (ftruncate(fileno(file_), good_size_) == 0) std::fseek(file_, good_size_, SEEK_SET);
    return e;
  }
  good_size_ += static_cast<long>(buffer_.size());
  return {};
}

Status SampleLogWriter::Sync() {
  if (!file_) return {};
  if (std::fflush(file_) != 0 || fsync(fileno(file_)) != 0) {
    const Error e = IoError(path_, "cannot sync");
    // What was written since the last sync may or may not be on the disk:
    // the file goes back to what is known to be there.
    std::clearerr(file_);
    if (ftruncate(fileno(file_), synced_size_) == 0 &&
        std::fseek(file_, synced_size_, SEEK_SET) == 0) {
      good_size_ = synced_size_;
    }
    return e;
  }
  synced_size_ = good_size_;
  return {};
}

void SampleLogWriter::Close() {
  if (file_) std::fclose(file_);
  file_ = nullptr;
}

Result<SampleLog> ReadSampleLog(const std::filesystem::path& path) {
  Result<std::string> bytes = ReadFile(path);
  if (!bytes) return bytes.error();
  return ParseSampleLog(*bytes, path.string());
}

Result<SampleLog> ParseSampleLog(std::string_view bytes, const std::string& name) {
  const std::string header = Header();
  if (bytes.size() < header.size() ||
      bytes.compare(0, sizeof(kSampleLogMagic), header.substr(0, sizeof(kSampleLogMagic))) != 0) {
    return Error{name + ": not a posewatch sample log (bad magic)"};
  }
  if (bytes.compare(0, header.size(), header) != 0) {
    return Error{name + ": sample log format version differs from " +
                 std::to_string(kSampleLogVersion)};
  }
  SampleLog log;
  size_t at = header.size();
  while (at < bytes.size()) {
    if (at + kFrameHeaderBytes > bytes.size()) {
      log.torn_tail = true;
      break;
    }
    const uint32_t size = FrameLength(bytes.data() + at);
    if (size > kMaxFrameBytes) {
      return Error{name + ": record at byte " + std::to_string(at) + " claims " +
                   std::to_string(size) + " bytes"};
    }
    if (at + kFrameHeaderBytes + size > bytes.size()) {
      log.torn_tail = true;
      break;
    }
    wire::SampleBatch batch;
    if (!ParsePayload(bytes.substr(at + kFrameHeaderBytes, size), &batch)) {
      return Error{name + ": corrupt record at byte " + std::to_string(at)};
    }
    log.batches.push_back(std::move(batch));
    at += kFrameHeaderBytes + size;
  }
  log.good_bytes = at;
  log.file_bytes = bytes.size();
  return log;
}

}  // namespace posewatch
