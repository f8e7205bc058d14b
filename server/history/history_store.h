#pragma once
// The server's memory in SQLite: patients, their sessions' recordings (the
// folders on disk), activity segments, and alerts with their
// acknowledgements. The schema is versioned (PRAGMA user_version) and
// migrated forward on open; every write is one transaction, with the
// journal synchronous, so a crash or power loss leaves no half-written row.
// A recording is entered before its folder is made, and on open the data
// folder is reconciled: a recording on disk the database does not know is
// entered, one cut short by a crash is marked interrupted.

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/util/result.h"
#include "server/surveillance/activity_timeline.h"
#include "server/surveillance/alert_event.h"
#include "server/surveillance/trunk_posture.h"

struct sqlite3;

namespace posewatch {

// A take being written from the cluster's stream, in the patient's folder
// under this name and the run's number: no take until it is whole (and
// removed when the history is opened, as a crash left it).
inline constexpr std::string_view kTakeoverPrefix = ".takeover-";

inline constexpr int kHistorySchemaVersion = 2;

struct RecordingRow {
  int64_t id = 0;
  std::string patient;
  uint64_t run_id = 0;
  int64_t started_us = 0, ended_us = 0;
  std::string folder;
  std::string state;  // recording, complete, interrupted
  int64_t samples = 0, poses = 0;
};

struct AlertRow {
  int64_t id = 0;
  int64_t recording = 0;
  std::string patient;
  AlertEvent event;
  int64_t raised_us = 0;
  std::string state;  // open, acknowledged, closed
  std::string acknowledged_by;
  int64_t acknowledged_us = 0;
};

struct DailySummary {
  std::string day;  // YYYY-MM-DD, UTC
  ActivitySummary activity;
  std::map<std::string, double> posture_seconds;  // upright, sitting, lying
  int alerts = 0;
};

class HistoryStore {
 public:
  // kWrite (the server, the one writer): opens, creating or migrating,
  // DATA/history.sqlite and reconciles DATA. kRead (posewatch-history, any
  // number, while the server runs): a read-only connection that changes
  // nothing, not even a crashed take's state; it needs the current schema.
  enum class Access { kWrite, kRead };
  static Result<std::unique_ptr<HistoryStore>> Open(const std::filesystem::path& data_dir,
                                                    Access access = Access::kWrite);
  ~HistoryStore();

  // Entered before the folder exists (see the header comment).
  Result<int64_t> BeginRecording(const std::string& patient, uint64_t run_id,
                                 const std::filesystem::path& folder, int64_t started_us);
  Status EndRecording(int64_t recording, int64_t ended_us, int64_t samples, int64_t poses);
  Status ResumeRecording(int64_t recording);
  // The recording row of FOLDER, if any.
  Result<std::optional<RecordingRow>> FindRecording(const std::filesystem::path& folder);

  Status AddSegment(int64_t recording, const ActivitySegment& segment, int64_t start_us);
  Status AddPosture(int64_t recording, const PostureSegment& posture, int64_t start_us);
  Result<int64_t> AddAlert(int64_t recording, const std::string& patient, const AlertEvent& event,
                           int64_t raised_us);
  // False when no such alert.
  Result<bool> SetAlertState(int64_t id, const std::string& state, const std::string& by,
                             int64_t at_us);

  Result<std::vector<RecordingRow>> Recordings(const std::string& patient);
  Result<std::vector<AlertRow>> Alerts(const std::string& patient, bool open_only);
  // The days (UTC) of what began in [FROM_US, TO_US), oldest first.
  Result<std::vector<DailySummary>> Days(const std::string& patient, int64_t from_us = INT64_MIN,
                                         int64_t to_us = INT64_MAX);
  // CSV exports: the timeline and the alerts of a patient.
  Result<std::string> TimelineCsv(const std::string& patient);
  Result<std::string> AlertsCsv(const std::string& patient);

  int schema_version() const { return version_; }

 private:
  explicit HistoryStore(sqlite3* db) : db_(db) {}
  Status Migrate();
  Status Reconcile(const std::filesystem::path& data_dir);
  Status Exec(const std::string& sql);

  sqlite3* db_;
  int version_ = 0;
  std::mutex mutex_;  // one writer at a time: the io thread and session workers share it
};

}  // namespace posewatch
