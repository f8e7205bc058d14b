#include "server/history/history_store.h"

#include <sqlite3.h>

#include <ctime>
#include <map>
#include <sstream>

#include "common/util/file_io.h"
#include "common/util/utc_time.h"

namespace posewatch {
namespace {

// Migrations: entry N takes the schema from version N to N + 1.
const char* const kMigrations[] = {
    R"(CREATE TABLE patients(
         id TEXT PRIMARY KEY);
       CREATE TABLE recordings(
         id INTEGER PRIMARY KEY AUTOINCREMENT,
         patient TEXT NOT NULL REFERENCES patients(id),
         run_id INTEGER NOT NULL,
         started_us INTEGER NOT NULL,
         ended_us INTEGER NOT NULL DEFAULT 0,
         folder TEXT NOT NULL UNIQUE,
         state TEXT NOT NULL DEFAULT 'recording',
         samples INTEGER NOT NULL DEFAULT 0,
         poses INTEGER NOT NULL DEFAULT 0);
       CREATE TABLE segments(
         recording INTEGER NOT NULL REFERENCES recordings(id),
         label TEXT NOT NULL,
         start_s REAL NOT NULL,
         end_s REAL NOT NULL,
         start_us INTEGER NOT NULL,
         confidence REAL NOT NULL,
         steps INTEGER NOT NULL);
       CREATE TABLE alerts(
         id INTEGER PRIMARY KEY AUTOINCREMENT,
         recording INTEGER NOT NULL DEFAULT 0,
         patient TEXT NOT NULL,
         kind TEXT NOT NULL,
         severity INTEGER NOT NULL,
         t_s REAL NOT NULL,
         message TEXT NOT NULL,
         evidence TEXT NOT NULL,
         raised_us INTEGER NOT NULL,
         state TEXT NOT NULL DEFAULT 'open',
         acknowledged_by TEXT NOT NULL DEFAULT '',
         acknowledged_us INTEGER NOT NULL DEFAULT 0);
       CREATE INDEX segments_by_recording ON segments(recording);
       CREATE INDEX alerts_by_patient ON alerts(patient);)",
    // 2: the trunk's posture over time, beside the activities.
    R"(CREATE TABLE postures(
         recording INTEGER NOT NULL REFERENCES recordings(id),
         posture TEXT NOT NULL,
         start_s REAL NOT NULL,
         end_s REAL NOT NULL,
         start_us INTEGER NOT NULL);
       CREATE INDEX postures_by_recording ON postures(recording);)",
};
constexpr int kMigrationCount = sizeof(kMigrations) / sizeof(kMigrations[0]);
static_assert(kMigrationCount == kHistorySchemaVersion);

// One prepared statement, finalised on scope exit.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) stmt_ = nullptr;
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  bool ok() const { return stmt_ != nullptr; }
  Statement& Bind(int i, int64_t v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  Statement& Bind(int i, double v) {
    sqlite3_bind_double(stmt_, i, v);
    return *this;
  }
  Statement& Bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  // SQLITE_ROW, SQLITE_DONE or an error code.
  int Step() { return stmt_ ? sqlite3_step(stmt_) : SQLITE_ERROR; }
  int64_t Int(int c) const { return sqlite3_column_int64(stmt_, c); }
  double Real(int c) const { return sqlite3_column_double(stmt_, c); }
  std::string Text(int c) const {
    const unsigned char* t = sqlite3_column_text(stmt_, c);
    return t ? reinterpret_cast<const char*>(t) : "";
  }
  Error Failure(const std::string& what) const {
    return Error{"history: " + what + ": " + sqlite3_errmsg(db_)};
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

Status Done(Statement& s, const std::string& what) {
  if (!s.ok() || s.Step() != SQLITE_DONE) return s.Failure(what);
  return {};
}

std::string Day(int64_t us) {
  return FormatUtc(static_cast<std::time_t>(us / 1000000), "%Y-%m-%d");
}

std::string Csv(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

Result<std::unique_ptr<HistoryStore>> HistoryStore::Open(const std::filesystem::path& data_dir,
                                                         Access access) {
  const bool write = access == Access::kWrite;
  std::error_code ec;
  if (write) {
    std::filesystem::create_directories(data_dir, ec);
    // Recordings and history are the patient's: nobody else on the machine reads them.
    std::filesystem::permissions(data_dir, std::filesystem::perms::owner_all, ec);
  }
  const std::filesystem::path file = data_dir / "history.sqlite";
  sqlite3* db = nullptr;
  const int flags = write ? SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE : SQLITE_OPEN_READONLY;
  if (sqlite3_open_v2(file.c_str(), &db, flags, nullptr) != SQLITE_OK) {
    const std::string why = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return Error{file.string() + ": " + why};
  }
  std::unique_ptr<HistoryStore> store(new HistoryStore(db));
  sqlite3_busy_timeout(db, 2000);
  if (!write) {
    Statement v(db, "PRAGMA user_version");
    if (!v.ok() || v.Step() != SQLITE_ROW) {
      return WithContext(file.string(), v.Failure("reading the schema version"));
    }
    store->version_ = static_cast<int>(v.Int(0));
    if (store->version_ != kHistorySchemaVersion) {
      return Error{file.string() + ": history schema version " + std::to_string(store->version_) +
                   ", this tool reads " + std::to_string(kHistorySchemaVersion) +
                   " (the server migrates it when it starts)"};
    }
    return store;
  }
  // WAL with synchronous FULL: a committed transaction survives power loss.
  for (const char* pragma :
       {"PRAGMA journal_mode=WAL", "PRAGMA synchronous=FULL", "PRAGMA foreign_keys=ON"}) {
    if (Status s = store->Exec(pragma); !s) return WithContext(file.string(), s.error());
  }
  if (Status s = store->Migrate(); !s) return WithContext(file.string(), s.error());
  if (Status s = store->Reconcile(data_dir); !s) return s.error();
  return store;
}

HistoryStore::~HistoryStore() {
  sqlite3_close(db_);
}

Status HistoryStore::Exec(const std::string& sql) {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
    Error e{"history: " + std::string(message ? message : sqlite3_errmsg(db_))};
    sqlite3_free(message);
    return e;
  }
  return {};
}

Status HistoryStore::Migrate() {
  Statement v(db_, "PRAGMA user_version");
  if (!v.ok() || v.Step() != SQLITE_ROW) return v.Failure("reading the schema version");
  version_ = static_cast<int>(v.Int(0));
  if (version_ > kHistorySchemaVersion) {
    return Error{"history database schema version " + std::to_string(version_) +
                 " is newer than this server's (" + std::to_string(kHistorySchemaVersion) + ")"};
  }
  while (version_ < kHistorySchemaVersion) {
    // Each step and its version bump commit together or not at all.
    const std::string step = std::string("BEGIN IMMEDIATE;") + kMigrations[version_] +
                             ";PRAGMA user_version=" + std::to_string(version_ + 1) + ";COMMIT;";
    if (Status s = Exec(step); !s) {
      (void)Exec("ROLLBACK");
      return Error{"migrating the history to version " + std::to_string(version_ + 1) + ": " +
                   s.error().message};
    }
    ++version_;
  }
  return {};
}

Status HistoryStore::Reconcile(const std::filesystem::path& data_dir) {
  // Recordings cut short by a crash.
  if (Status s = Exec("UPDATE recordings SET state='interrupted' WHERE state='recording'"); !s) {
    return s;
  }
  // Folders on disk the database does not know (made by hand, or by a
  // server without a history): entered so nothing on disk is unaccounted for.
  std::error_code ec;
  for (const auto& patient : std::filesystem::directory_iterator(data_dir, ec)) {
    if (!patient.is_directory()) continue;
    for (const auto& take : std::filesystem::directory_iterator(patient.path(), ec)) {
      if (!take.is_directory()) continue;
      // A takeover a crash cut short: no take, and done again if its node comes back.
      if (take.path().filename().string().starts_with(kTakeoverPrefix)) {
        std::error_code gone;
        std::filesystem::remove_all(take.path(), gone);
        continue;
      }
      if (take.path().filename().string().starts_with(".")) continue;
      Result<std::optional<RecordingRow>> known = FindRecording(take.path());
      if (!known) return known.error();
      if (*known) continue;
      Result<std::string> run = ReadFile(take.path() / "run");
      const auto modified = std::filesystem::last_write_time(take.path(), ec);
      const int64_t started_us =
          ec ? 0
             : std::chrono::duration_cast<std::chrono::microseconds>(
                   std::chrono::file_clock::to_sys(modified).time_since_epoch())
                   .count();
      Result<int64_t> id = BeginRecording(patient.path().filename().string(),
                                          run ? std::strtoull(run->c_str(), nullptr, 10) : 0,
                                          take.path(), started_us);
      if (!id) return id.error();
      const bool complete = std::filesystem::exists(take.path() / "poses.bvh", ec);
      Statement u(db_, "UPDATE recordings SET state=? WHERE id=?");
      u.Bind(1, std::string(complete ? "complete" : "interrupted")).Bind(2, *id);
      if (Status s = Done(u, "marking a found recording"); !s) return s;
    }
  }
  return {};
}

Result<int64_t> HistoryStore::BeginRecording(const std::string& patient, uint64_t run_id,
                                             const std::filesystem::path& folder,
                                             int64_t started_us) {
  std::lock_guard lock(mutex_);
  if (Status s = Exec("BEGIN IMMEDIATE"); !s) return s.error();
  Statement p(db_, "INSERT OR IGNORE INTO patients(id) VALUES(?)");
  p.Bind(1, patient);
  Statement r(db_,
              "INSERT INTO recordings(patient, run_id, started_us, folder) VALUES(?, ?, ?, ?)");
  r.Bind(1, patient)
      .Bind(2, static_cast<int64_t>(run_id))
      .Bind(3, started_us)
      .Bind(4, folder.string());
  Status s = Done(p, "adding a patient");
  if (s) s = Done(r, "adding a recording");
  if (s) s = Exec("COMMIT");
  if (!s) {
    (void)Exec("ROLLBACK");
    return s.error();
  }
  return static_cast<int64_t>(sqlite3_last_insert_rowid(db_));
}

Status HistoryStore::EndRecording(int64_t recording, int64_t ended_us, int64_t samples,
                                  int64_t poses) {
  std::lock_guard lock(mutex_);
  Statement u(db_,
              "UPDATE recordings SET state='complete', ended_us=?, samples=?, poses=? WHERE id=?");
  u.Bind(1, ended_us).Bind(2, samples).Bind(3, poses).Bind(4, recording);
  return Done(u, "ending a recording");
}

Status HistoryStore::ResumeRecording(int64_t recording) {
  std::lock_guard lock(mutex_);
  Statement u(db_, "UPDATE recordings SET state='recording' WHERE id=?");
  u.Bind(1, recording);
  return Done(u, "resuming a recording");
}

Result<std::optional<RecordingRow>> HistoryStore::FindRecording(
    const std::filesystem::path& folder) {
  Statement q(db_,
              "SELECT id, patient, run_id, started_us, ended_us, folder, state, samples, poses "
              "FROM recordings WHERE folder=?");
  q.Bind(1, folder.string());
  const int rc = q.Step();
  if (rc == SQLITE_DONE) return std::optional<RecordingRow>();
  if (rc != SQLITE_ROW) return q.Failure("finding a recording");
  RecordingRow r{q.Int(0),  q.Text(1), static_cast<uint64_t>(q.Int(2)),
                 q.Int(3),  q.Int(4),  q.Text(5),
                 q.Text(6), q.Int(7),  q.Int(8)};
  return std::optional<RecordingRow>(r);
}

Status HistoryStore::AddSegment(int64_t recording, const ActivitySegment& seg, int64_t start_us) {
  std::lock_guard lock(mutex_);
  Statement i(db_,
              "INSERT INTO segments(recording, label, start_s, end_s, start_us, confidence, steps) "
              "VALUES(?, ?, ?, ?, ?, ?, ?)");
  i.Bind(1, recording).Bind(2, seg.label).Bind(3, seg.start).Bind(4, seg.end).Bind(5, start_us);
  i.Bind(6, seg.confidence).Bind(7, static_cast<int64_t>(seg.steps));
  return Done(i, "adding a segment");
}

Status HistoryStore::AddPosture(int64_t recording, const PostureSegment& p, int64_t start_us) {
  std::lock_guard lock(mutex_);
  Statement i(db_,
              "INSERT INTO postures(recording, posture, start_s, end_s, start_us) "
              "VALUES(?, ?, ?, ?, ?)");
  i.Bind(1, recording).Bind(2, std::string(PostureName(p.posture))).Bind(3, p.start);
  i.Bind(4, p.end).Bind(5, start_us);
  return Done(i, "adding a posture");
}

Result<int64_t> HistoryStore::AddAlert(int64_t recording, const std::string& patient,
                                       const AlertEvent& e, int64_t raised_us) {
  std::lock_guard lock(mutex_);
  std::ostringstream evidence;
  evidence << "{";
  for (size_t k = 0; k < e.evidence.size(); ++k) {
    evidence << (k ? ", " : "") << "\"" << e.evidence[k].first << "\": " << e.evidence[k].second;
  }
  evidence << "}";
  Statement i(db_,
              "INSERT INTO alerts(recording, patient, kind, severity, t_s, message, evidence, "
              "raised_us) VALUES(?, ?, ?, ?, ?, ?, ?, ?)");
  i.Bind(1, recording).Bind(2, patient).Bind(3, e.kind).Bind(4, static_cast<int64_t>(e.severity));
  i.Bind(5, e.time).Bind(6, e.message).Bind(7, evidence.str()).Bind(8, raised_us);
  if (Status s = Done(i, "adding an alert"); !s) return s.error();
  return static_cast<int64_t>(sqlite3_last_insert_rowid(db_));
}

Result<bool> HistoryStore::SetAlertState(int64_t id, const std::string& state,
                                         const std::string& by, int64_t at_us) {
  std::lock_guard lock(mutex_);
  Statement u(db_, "UPDATE alerts SET state=?, acknowledged_by=?, acknowledged_us=? WHERE id=?");
  u.Bind(1, state).Bind(2, by).Bind(3, at_us).Bind(4, id);
  if (Status s = Done(u, "updating an alert"); !s) return s.error();
  return sqlite3_changes(db_) > 0;
}

Result<std::vector<RecordingRow>> HistoryStore::Recordings(const std::string& patient) {
  Statement q(db_,
              "SELECT id, patient, run_id, started_us, ended_us, folder, state, samples, poses "
              "FROM recordings WHERE patient=? ORDER BY started_us, id");
  q.Bind(1, patient);
  std::vector<RecordingRow> rows;
  for (int rc; (rc = q.Step()) != SQLITE_DONE;) {
    if (rc != SQLITE_ROW) return q.Failure("listing recordings");
    rows.push_back({q.Int(0), q.Text(1), static_cast<uint64_t>(q.Int(2)), q.Int(3), q.Int(4),
                    q.Text(5), q.Text(6), q.Int(7), q.Int(8)});
  }
  return rows;
}

Result<std::vector<AlertRow>> HistoryStore::Alerts(const std::string& patient, bool open_only) {
  Statement q(db_, open_only ? "SELECT id, recording, patient, kind, severity, t_s, message, "
                               "raised_us, state, acknowledged_by, acknowledged_us FROM alerts "
                               "WHERE patient=? AND state != 'closed' ORDER BY id"
                             : "SELECT id, recording, patient, kind, severity, t_s, message, "
                               "raised_us, state, acknowledged_by, acknowledged_us FROM alerts "
                               "WHERE patient=? ORDER BY id");
  q.Bind(1, patient);
  std::vector<AlertRow> rows;
  for (int rc; (rc = q.Step()) != SQLITE_DONE;) {
    if (rc != SQLITE_ROW) return q.Failure("listing alerts");
    AlertRow a;
    a.id = q.Int(0);
    a.recording = q.Int(1);
    a.patient = q.Text(2);
    a.event.kind = q.Text(3);
    a.event.severity = static_cast<AlertSeverity>(q.Int(4));
    a.event.time = q.Real(5);
    a.event.message = q.Text(6);
    a.raised_us = q.Int(7);
    a.state = q.Text(8);
    a.acknowledged_by = q.Text(9);
    a.acknowledged_us = q.Int(10);
    rows.push_back(std::move(a));
  }
  return rows;
}

Result<std::vector<DailySummary>> HistoryStore::Days(const std::string& patient, int64_t from_us,
                                                     int64_t to_us) {
  Statement q(db_,
              "SELECT s.label, s.start_s, s.end_s, s.start_us, s.steps FROM segments s JOIN "
              "recordings r ON s.recording = r.id WHERE r.patient=? AND s.start_us>=? AND "
              "s.start_us<? ORDER BY s.start_us, s.rowid");
  q.Bind(1, patient);
  q.Bind(2, from_us);
  q.Bind(3, to_us);
  std::map<std::string, DailySummary> days;
  std::string previous;
  for (int rc; (rc = q.Step()) != SQLITE_DONE;) {
    if (rc != SQLITE_ROW) return q.Failure("summarising days");
    const std::string label = q.Text(0);
    DailySummary& d = days[Day(q.Int(3))];
    const double seconds = q.Real(2) - q.Real(1);
    d.activity.seconds[label] += seconds;
    if (label == "walk") {
      d.activity.walking_seconds += seconds;
      d.activity.steps += static_cast<int>(q.Int(4));
    }
    if (previous == "sit" && IsUprightActivity(label)) ++d.activity.sit_to_stand;
    previous = label;
  }
  Statement p(db_,
              "SELECT s.posture, s.start_s, s.end_s, s.start_us FROM postures s JOIN "
              "recordings r ON s.recording = r.id WHERE r.patient=? AND s.start_us>=? AND "
              "s.start_us<?");
  p.Bind(1, patient);
  p.Bind(2, from_us);
  p.Bind(3, to_us);
  for (int rc; (rc = p.Step()) != SQLITE_DONE;) {
    if (rc != SQLITE_ROW) return p.Failure("summarising postures");
    days[Day(p.Int(3))].posture_seconds[p.Text(0)] += p.Real(2) - p.Real(1);
  }
  Statement a(db_, "SELECT raised_us FROM alerts WHERE patient=? AND raised_us>=? AND raised_us<?");
  a.Bind(1, patient);
  a.Bind(2, from_us);
  a.Bind(3, to_us);
  for (int rc; (rc = a.Step()) != SQLITE_DONE;) {
    if (rc != SQLITE_ROW) return a.Failure("counting alerts");
    ++days[Day(a.Int(0))].alerts;
  }
  std::vector<DailySummary> out;
  for (auto& [day, d] : days) {
    d.day = day;
    out.push_back(d);
  }
  return out;
}

Result<std::string> HistoryStore::TimelineCsv(const std::string& patient) {
  Statement q(db_,
              "SELECT r.folder, s.label, s.start_s, s.end_s, s.start_us, s.confidence, s.steps "
              "FROM segments s JOIN recordings r ON s.recording = r.id WHERE r.patient=? "
              "ORDER BY s.start_us, s.rowid");
  q.Bind(1, patient);
  std::ostringstream out;
  out << "recording,activity,start_s,end_s,start_utc_us,confidence,steps\n";
  for (int rc; (rc = q.Step()) != SQLITE_DONE;) {
    if (rc != SQLITE_ROW) return q.Failure("exporting the timeline");
    out << Csv(q.Text(0)) << "," << Csv(q.Text(1)) << "," << q.Real(2) << "," << q.Real(3) << ","
        << q.Int(4) << "," << q.Real(5) << "," << q.Int(6) << "\n";
  }
  return out.str();
}

Result<std::string> HistoryStore::AlertsCsv(const std::string& patient) {
  Result<std::vector<AlertRow>> alerts = Alerts(patient, false);
  if (!alerts) return alerts.error();
  std::ostringstream out;
  out << "id,kind,severity,t_s,raised_utc_us,state,acknowledged_by,acknowledged_utc_us,message\n";
  for (const AlertRow& a : *alerts) {
    out << a.id << "," << a.event.kind << "," << SeverityName(a.event.severity) << ","
        << a.event.time << "," << a.raised_us << "," << a.state << "," << Csv(a.acknowledged_by)
        << "," << a.acknowledged_us << "," << Csv(a.event.message) << "\n";
  }
  return out.str();
}

}  // namespace posewatch
