#pragma once
// A file of sample batches: the capture node's --record log, its spool and
// the server's per-session capture log. An 8-byte magic, a 4-byte big-endian
// format version, then SampleBatch records framed as on the wire. Records are
// appended and flushed one by one, so a crash leaves at most a torn last
// record, which the reader reports and skips.

#include <cstdio>
#include <filesystem>
#include <vector>

#include "common/util/result.h"
#include "proto/posewatch.pb.h"

namespace posewatch {

inline constexpr char kSampleLogMagic[8] = {'P', 'W', 'S', 'A', 'M', 'P', 'L', 'E'};
inline constexpr uint32_t kSampleLogVersion = 1;

struct SampleLog;

class SampleLogWriter {
 public:
  SampleLogWriter() = default;
  SampleLogWriter(const SampleLogWriter&) = delete;
  SampleLogWriter& operator=(const SampleLogWriter&) = delete;
  ~SampleLogWriter();

  // Creates PATH (TRUNCATE) or appends to a valid log there.
  Status Open(const std::filesystem::path& path, bool truncate);
  // Appends to the log at PATH as READ found it just before (an hour of
  // samples is not read twice): after its last whole record, over a torn
  // tail. An error when the file is no longer what was read.
  Status Continue(const std::filesystem::path& path, const SampleLog& read);
  // Appends one batch and hands it to the OS; a full disk is an error and
  // leaves the file ending at the previous record.
  Status Append(const wire::SampleBatch& batch);
  // Forces what was appended to the disk. On failure the file is cut back
  // to where the last successful sync left it.
  Status Sync();
  void Close();
  bool is_open() const { return file_ != nullptr; }
  // Where the last whole record ends: the file's size once synced.
  size_t bytes() const { return static_cast<size_t>(good_size_); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::FILE* file_ = nullptr;
  std::filesystem::path path_;
  long good_size_ = 0;    // end of the last whole record
  long synced_size_ = 0;  // end of what the last sync made durable
  std::string buffer_;
};

struct SampleLog {
  std::vector<wire::SampleBatch> batches;
  bool torn_tail = false;  // the last record was cut short (and dropped)
  size_t good_bytes = 0;   // where the last whole record ends
  size_t file_bytes = 0;   // the file's size as it was read
};

// Reads a whole log. A bad magic, another version or a corrupt record is an
// error naming the file and the record's byte offset.
Result<SampleLog> ReadSampleLog(const std::filesystem::path& path);
// The same over a log's bytes; NAME is for messages.
Result<SampleLog> ParseSampleLog(std::string_view bytes, const std::string& name);

}  // namespace posewatch
