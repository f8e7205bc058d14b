#include "proto/sample_log.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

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
    SampleLogReader read;
    Status s = read.Open(path);
    if (s) s = read.ReadToEnd([](wire::SampleBatch&) {});
    if (!s) return s;
    return Continue(path, read.good_bytes(), read.file_bytes());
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

Status SampleLogWriter::Continue(const std::filesystem::path& path, size_t good_bytes,
                                 size_t file_bytes) {
  Close();
  path_ = path;
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  // Anything else (appended since, or cut) would be lost or misread.
  if (ec || size != file_bytes || good_bytes < Header().size() || good_bytes > size) {
    return Error{
        path.string() + ": not the log that was read (" +
        (ec ? ec.message()
            : std::to_string(size) + " bytes, " + std::to_string(file_bytes) + " when read)")};
  }
  file_ = std::fopen(path.c_str(), "r+b");
  if (!file_) return IoError(path, "cannot open");
  // Append after the last whole record: a torn tail is overwritten.
  good_size_ = synced_size_ = static_cast<long>(good_bytes);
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

Status SampleLogReader::Open(const std::filesystem::path& path, size_t until) {
  in_.reset();
  name_ = path.string();
  auto file = std::make_unique<std::ifstream>(path, std::ios::binary);
  if (!*file) return IoError(path, "cannot open");
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return Error{name_ + ": " + ec.message()};
  end_ = until > 0 ? std::min<size_t>(until, size) : size;
  in_ = std::move(file);
  return Start();
}

Status SampleLogReader::OpenBytes(std::string bytes, const std::string& name) {
  name_ = name;
  end_ = bytes.size();
  in_ = std::make_unique<std::istringstream>(std::move(bytes));
  return Start();
}

Status SampleLogReader::Start() {
  at_ = 0;
  torn_ = failed_ = false;
  const std::string header = Header();
  std::string got(std::min(header.size(), end_), '\0');
  if (!in_->read(got.data(), static_cast<std::streamsize>(got.size()))) {
    in_.reset();
    return Error{name_ + ": cannot read its header"};
  }
  if (got.size() < header.size() ||
      got.compare(0, sizeof(kSampleLogMagic), header, 0, sizeof(kSampleLogMagic)) != 0) {
    in_.reset();
    return Error{name_ + ": not a posewatch sample log (bad magic)"};
  }
  if (got != header) {
    in_.reset();
    return Error{name_ + ": sample log format version differs from " +
                 std::to_string(kSampleLogVersion)};
  }
  at_ = header.size();
  return {};
}

Result<bool> SampleLogReader::Next(wire::SampleBatch* batch) {
  // An error stays: after it, the file is no longer read where a record starts.
  Result<bool> next = ReadRecord(batch);
  failed_ = !next;
  return next;
}

Result<bool> SampleLogReader::ReadRecord(wire::SampleBatch* batch) {
  if (failed_) return Error{name_ + ": not read past its error at byte " + std::to_string(at_)};
  if (!in_ || at_ >= end_ || torn_) return false;
  if (at_ + kFrameHeaderBytes > end_) {
    torn_ = true;
    return false;
  }
  char length[kFrameHeaderBytes];
  if (!in_->read(length, kFrameHeaderBytes)) {
    return Error{name_ + ": cannot read the record at byte " + std::to_string(at_)};
  }
  const uint32_t size = FrameLength(length);
  if (size > kMaxFrameBytes) {
    return Error{name_ + ": record at byte " + std::to_string(at_) + " claims " +
                 std::to_string(size) + " bytes"};
  }
  if (at_ + kFrameHeaderBytes + size > end_) {
    torn_ = true;
    return false;
  }
  record_.resize(size);
  if (!in_->read(record_.data(), size)) {
    return Error{name_ + ": cannot read the record at byte " + std::to_string(at_)};
  }
  batch->Clear();
  if (!ParsePayload(record_, batch)) {
    return Error{name_ + ": corrupt record at byte " + std::to_string(at_)};
  }
  at_ += kFrameHeaderBytes + size;
  return true;
}

Status SampleLogReader::ReadToEnd(const std::function<void(wire::SampleBatch&)>& each) {
  wire::SampleBatch batch;
  for (;;) {
    Result<bool> more = Next(&batch);
    if (!more) return more.error();
    if (!*more) return {};
    each(batch);
  }
}

namespace {

Result<SampleLog> ReadAll(SampleLogReader& reader) {
  SampleLog log;
  Status s =
      reader.ReadToEnd([&log](wire::SampleBatch& b) { log.batches.push_back(std::move(b)); });
  if (!s) return s.error();
  log.torn_tail = reader.torn_tail();
  log.good_bytes = reader.good_bytes();
  log.file_bytes = reader.file_bytes();
  return log;
}

}  // namespace

Result<SampleLog> ReadSampleLog(const std::filesystem::path& path) {
  SampleLogReader reader;
  if (Status s = reader.Open(path); !s) return s.error();
  return ReadAll(reader);
}

Result<SampleLog> ParseSampleLog(std::string_view bytes, const std::string& name) {
  SampleLogReader reader;
  if (Status s = reader.OpenBytes(std::string(bytes), name); !s) return s.error();
  return ReadAll(reader);
}

}  // namespace posewatch
