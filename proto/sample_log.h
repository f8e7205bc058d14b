#pragma once
// A file of sample batches: the capture node's --record log, its spool and
// the server's per-session capture log. An 8-byte magic, a 4-byte big-endian
// format version, then SampleBatch records framed as on the wire. Records are
// appended and flushed one by one, so a crash leaves at most a torn last
// record, which the reader reports and skips.

#include <cstdio>
#include <filesystem>
#include <functional>
#include <istream>
#include <memory>
#include <string>
#include <vector>

#include "common/util/result.h"
#include "proto/posewatch.pb.h"

namespace posewatch {

inline constexpr char kSampleLogMagic[8] = {'P', 'W', 'S', 'A', 'M', 'P', 'L', 'E'};
inline constexpr uint32_t kSampleLogVersion = 1;

class SampleLogWriter {
 public:
  SampleLogWriter() = default;
  SampleLogWriter(const SampleLogWriter&) = delete;
  SampleLogWriter& operator=(const SampleLogWriter&) = delete;
  ~SampleLogWriter();

  // Creates PATH (TRUNCATE) or appends to a valid log there.
  Status Open(const std::filesystem::path& path, bool truncate);
  // Appends to the log at PATH as reading it found it just before (an hour
  // of samples is not read twice): after its last whole record at
  // GOOD_BYTES, over a torn tail. An error when the file is no longer the
  // FILE_BYTES that were read.
  Status Continue(const std::filesystem::path& path, size_t good_bytes, size_t file_bytes);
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

// Reads a log one record at a time, so that an hour of samples is never
// held whole. A bad magic, another version or a corrupt record is an error
// naming the file and the record's byte offset.
class SampleLogReader {
 public:
  // The log at PATH, up to UNTIL bytes of it (0: all of it; a log appended
  // to meanwhile is read as it was), its header checked.
  Status Open(const std::filesystem::path& path, size_t until = 0);
  // The same over a log's BYTES; NAME is for messages.
  Status OpenBytes(std::string bytes, const std::string& name);
  // The next batch (true), or the end (false): after the last whole record,
  // and a torn one after it is dropped (torn_tail).
  Result<bool> Next(wire::SampleBatch* batch);
  // Every batch left, each to EACH in turn, or the first error.
  Status ReadToEnd(const std::function<void(wire::SampleBatch&)>& each);
  bool torn_tail() const { return torn_; }
  size_t good_bytes() const { return at_; }   // where the last whole record read ends
  size_t file_bytes() const { return end_; }  // the size read from
  const std::string& name() const { return name_; }

 private:
  Status Start();  // checks the header
  Result<bool> ReadRecord(wire::SampleBatch* batch);
  std::unique_ptr<std::istream> in_;
  std::string name_;
  size_t end_ = 0, at_ = 0;
  bool torn_ = false;
  bool failed_ = false;  // an error was returned: nothing more is read
  std::string record_;   // reused for each record's bytes
};

// Reads a whole log (SampleLogReader's errors).
Result<SampleLog> ReadSampleLog(const std::filesystem::path& path);
// The same over a log's bytes; NAME is for messages.
Result<SampleLog> ParseSampleLog(std::string_view bytes, const std::string& name);

}  // namespace posewatch
