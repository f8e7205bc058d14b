#include "server/history/history_store.h"

#include <sqlite3.h>

#include <gtest/gtest.h>

#include "common/util/file_io.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

constexpr int64_t kDay = 86400LL * 1000000;
constexpr int64_t kNoon = 1765800000LL * 1000000;  // 2025-12-15 12:00 UTC

TEST(HistoryStore, KeepsRecordingsSegmentsAndAlertsAcrossReopening) {
  testing::ScratchDir dir;
  int64_t alert = 0;
  {
    Result<std::unique_ptr<HistoryStore>> h = HistoryStore::Open(dir.path());
    ASSERT_TRUE(h.ok()) << h.error().message;
    EXPECT_EQ((*h)->schema_version(), kHistorySchemaVersion);
    Result<int64_t> rec = (*h)->BeginRecording("ward-3", 7, dir.path() / "ward-3" / "a", kNoon);
    ASSERT_TRUE(rec.ok()) << rec.error().message;
    ASSERT_TRUE((*h)->AddSegment(*rec, {"sit", 0, 600, 0.9, 0}, kNoon).ok());
    ASSERT_TRUE((*h)->AddSegment(*rec, {"walk", 600, 660, 0.8, 90}, kNoon + 600000000).ok());
    ASSERT_TRUE((*h)->AddSegment(*rec, {"sit", 660, 700, 0.7, 0}, kNoon + 660000000).ok());
    ASSERT_TRUE((*h)->AddSegment(*rec, {"walk", 700, 730, 0.8, 40}, kNoon + kDay).ok());
    ASSERT_TRUE((*h)->AddPosture(*rec, {Posture::kSitting, 0, 600}, kNoon).ok());
    ASSERT_TRUE((*h)->AddPosture(*rec, {Posture::kLying, 650, 700}, kNoon + 650000000).ok());
    Result<int64_t> a = (*h)->AddAlert(
        *rec, "ward-3",
        {"fall", AlertSeverity::kCritical, 650, "a fall, \"hard\"", {{"impact_g", 3.5}}},
        kNoon + 650000000);
    ASSERT_TRUE(a.ok());
    alert = *a;
    ASSERT_TRUE((*h)->EndRecording(*rec, kNoon + 700000000, 70000, 21000).ok());
  }
  Result<std::unique_ptr<HistoryStore>> h = HistoryStore::Open(dir.path());
  ASSERT_TRUE(h.ok());
  Result<std::vector<RecordingRow>> recs = (*h)->Recordings("ward-3");
  ASSERT_TRUE(recs.ok());
  ASSERT_EQ(recs->size(), 1u);
  EXPECT_EQ((*recs)[0].state, "complete");
  EXPECT_EQ((*recs)[0].poses, 21000);
  Result<std::vector<AlertRow>> open = (*h)->Alerts("ward-3", true);
  ASSERT_TRUE(open.ok());
  ASSERT_EQ(open->size(), 1u);
  EXPECT_EQ((*open)[0].state, "open");
  // Acknowledged by one person, then closed by another.
  ASSERT_TRUE(*(*h)->SetAlertState(alert, "acknowledged", "nurse Jo", kNoon + 700000000));
  EXPECT_EQ((*(*h)->Alerts("ward-3", true))[0].acknowledged_by, "nurse Jo");
  ASSERT_TRUE(*(*h)->SetAlertState(alert, "closed", "Dr Lee", kNoon + 800000000));
  EXPECT_TRUE((*h)->Alerts("ward-3", true)->empty());
  EXPECT_FALSE(*(*h)->SetAlertState(alert + 100, "closed", "x", 0));

  Result<std::vector<DailySummary>> days = (*h)->Days("ward-3");
  ASSERT_TRUE(days.ok());
  ASSERT_EQ(days->size(), 2u);
  EXPECT_EQ((*days)[0].day, "2025-12-15");
  EXPECT_NEAR((*days)[0].activity.seconds.at("sit"), 640, 1e-9);
  EXPECT_EQ((*days)[0].activity.sit_to_stand, 1);
  EXPECT_EQ((*days)[0].activity.steps, 90);
  EXPECT_EQ((*days)[0].alerts, 1);
  EXPECT_NEAR((*days)[0].posture_seconds.at("sitting"), 600, 1e-9);
  EXPECT_NEAR((*days)[0].posture_seconds.at("lying"), 50, 1e-9);
  EXPECT_EQ((*days)[1].activity.sit_to_stand, 1);  // across midnight: the sit was the day before
  // One day alone, as a session asks for today's.
  Result<std::vector<DailySummary>> second =
      (*h)->Days("ward-3", kNoon + kDay / 2, kNoon + kDay + kDay / 2);
  ASSERT_TRUE(second.ok());
  ASSERT_EQ(second->size(), 1u);
  EXPECT_EQ((*second)[0].day, "2025-12-16");
  EXPECT_NEAR((*second)[0].activity.seconds.at("walk"), 30, 1e-9);
  EXPECT_EQ((*second)[0].alerts, 0);
  EXPECT_TRUE((*second)[0].posture_seconds.empty());

  Result<std::string> timeline = (*h)->TimelineCsv("ward-3");
  ASSERT_TRUE(timeline.ok());
  EXPECT_EQ(timeline->substr(0, timeline->find('\n')),
            "recording,activity,start_s,end_s,start_utc_us,confidence,steps");
  EXPECT_NE(timeline->find(",walk,600,660,"), std::string::npos);
  Result<std::string> alerts = (*h)->AlertsCsv("ward-3");
  ASSERT_TRUE(alerts.ok());
  EXPECT_NE(alerts->find("fall,critical,650"), std::string::npos);
  EXPECT_NE(alerts->find("\"a fall, \"\"hard\"\"\""), std::string::npos);  // quoted for CSV
}

TEST(HistoryStore, AfterACrashNothingOnDiskIsUnknown) {
  testing::ScratchDir dir;
  {
    Result<std::unique_ptr<HistoryStore>> h = HistoryStore::Open(dir.path());
    ASSERT_TRUE(h.ok());
    ASSERT_TRUE((*h)->BeginRecording("ward-3", 1, dir.path() / "ward-3" / "a", 1).ok());
  }  // the server dies mid-take
  // A folder written by a server that had no history.
  std::filesystem::create_directories(dir.path() / "ward-3" / "b");
  ASSERT_TRUE(WriteFileAtomically(dir.path() / "ward-3" / "b" / "run", "42").ok());
  ASSERT_TRUE(WriteFileAtomically(dir.path() / "ward-3" / "b" / "poses.bvh", "x").ok());
  // A takeover the crash cut short: no take, and removed.
  std::filesystem::create_directories(dir.path() / "ward-3" / ".takeover-7");
  ASSERT_TRUE(
      WriteFileAtomically(dir.path() / "ward-3" / ".takeover-7" / "capture.pwlog", "x").ok());
  Result<std::unique_ptr<HistoryStore>> h = HistoryStore::Open(dir.path());
  ASSERT_TRUE(h.ok()) << h.error().message;
  Result<std::vector<RecordingRow>> recs = (*h)->Recordings("ward-3");
  ASSERT_TRUE(recs.ok());
  ASSERT_EQ(recs->size(), 2u);
  EXPECT_EQ((*recs)[0].state, "interrupted");
  EXPECT_EQ((*recs)[1].state, "complete");
  EXPECT_EQ((*recs)[1].run_id, 42u);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "ward-3" / ".takeover-7"));
}

TEST(HistoryStore, AVersionOneHistoryIsMigratedKeepingItsRows) {
  testing::ScratchDir dir;
  {
    // What a server of schema 1 left: its tables and a recording, no postures.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir.path() / "history.sqlite").c_str(), &db), SQLITE_OK);
    const char* v1 =
        "CREATE TABLE patients(id TEXT PRIMARY KEY);"
        "CREATE TABLE recordings(id INTEGER PRIMARY KEY AUTOINCREMENT, patient TEXT NOT NULL, "
        "run_id INTEGER NOT NULL, started_us INTEGER NOT NULL, ended_us INTEGER NOT NULL DEFAULT "
        "0, "
        "folder TEXT NOT NULL UNIQUE, state TEXT NOT NULL DEFAULT 'recording', samples INTEGER NOT "
        "NULL DEFAULT 0, poses INTEGER NOT NULL DEFAULT 0);"
        "CREATE TABLE segments(recording INTEGER NOT NULL, label TEXT NOT NULL, start_s REAL NOT "
        "NULL, end_s REAL NOT NULL, start_us INTEGER NOT NULL, confidence REAL NOT NULL, steps "
        "INTEGER NOT NULL);"
        "CREATE TABLE alerts(id INTEGER PRIMARY KEY AUTOINCREMENT, recording INTEGER NOT NULL "
        "DEFAULT 0, patient TEXT NOT NULL, kind TEXT NOT NULL, severity INTEGER NOT NULL, t_s REAL "
        "NOT NULL, message TEXT NOT NULL, evidence TEXT NOT NULL, raised_us INTEGER NOT NULL, "
        "state "
        "TEXT NOT NULL DEFAULT 'open', acknowledged_by TEXT NOT NULL DEFAULT '', acknowledged_us "
        "INTEGER NOT NULL DEFAULT 0);"
        "INSERT INTO patients VALUES('ward-3');"
        "INSERT INTO recordings(patient, run_id, started_us, folder, state) "
        "VALUES('ward-3', 7, 1, '/gone', 'complete');"
        "INSERT INTO segments VALUES(1, 'walk', 0, 60, 1765800000000000, 0.9, 80);"
        "PRAGMA user_version=1;";
    ASSERT_EQ(sqlite3_exec(db, v1, nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  Result<std::unique_ptr<HistoryStore>> h = HistoryStore::Open(dir.path());
  ASSERT_TRUE(h.ok()) << h.error().message;
  EXPECT_EQ((*h)->schema_version(), 2);
  Result<std::vector<DailySummary>> days = (*h)->Days("ward-3");
  ASSERT_TRUE(days.ok()) << days.error().message;
  ASSERT_EQ(days->size(), 1u);
  EXPECT_EQ((*days)[0].activity.steps, 80);
  EXPECT_TRUE((*days)[0].posture_seconds.empty());
  ASSERT_TRUE((*h)->AddPosture(1, {Posture::kUpright, 0, 60}, 1765800000000000).ok());
}

TEST(HistoryStore, ANewerSchemaIsRefusedNotTouched) {
  testing::ScratchDir dir;
  { ASSERT_TRUE(HistoryStore::Open(dir.path()).ok()); }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir.path() / "history.sqlite").c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "PRAGMA user_version=99", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  Result<std::unique_ptr<HistoryStore>> h = HistoryStore::Open(dir.path());
  ASSERT_FALSE(h.ok());
  EXPECT_NE(h.error().message.find("version 99 is newer"), std::string::npos) << h.error().message;
}

TEST(HistoryStore, AFileThatIsNotADatabaseIsAClearError) {
  testing::ScratchDir dir;
  ASSERT_TRUE(WriteFileAtomically(dir.path() / "history.sqlite", std::string(4096, 'x')).ok());
  Result<std::unique_ptr<HistoryStore>> h = HistoryStore::Open(dir.path());
  ASSERT_FALSE(h.ok());
  EXPECT_NE(h.error().message.find("history.sqlite"), std::string::npos) << h.error().message;
}

// posewatch-history reads while the server records: it changes nothing, not
// the live take's state, and a relative data path adds no rows.
TEST(HistoryStore, ReadAccessChangesNothingWhileTheServerRecords) {
  testing::ScratchDir dir;
  Result<std::unique_ptr<HistoryStore>> server = HistoryStore::Open(dir.path());
  ASSERT_TRUE(server.ok()) << server.error().message;
  std::filesystem::create_directories(dir.path() / "ward-3" / "live");
  ASSERT_TRUE((*server)->BeginRecording("ward-3", 7, dir.path() / "ward-3" / "live", kNoon).ok());
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir.path().parent_path());
  Result<std::unique_ptr<HistoryStore>> reader =
      HistoryStore::Open(dir.path().filename(), HistoryStore::Access::kRead);
  std::filesystem::current_path(cwd);
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  Result<std::vector<RecordingRow>> seen = (*reader)->Recordings("ward-3");
  ASSERT_TRUE(seen.ok());
  ASSERT_EQ(seen->size(), 1u);
  EXPECT_EQ((*seen)[0].state, "recording");
  // It cannot write even if asked to.
  EXPECT_FALSE((*reader)->BeginRecording("ward-3", 8, dir.path() / "ward-3" / "x", kNoon).ok());
  Result<std::vector<RecordingRow>> after = (*server)->Recordings("ward-3");
  ASSERT_EQ(after->size(), 1u);
  EXPECT_EQ((*after)[0].state, "recording");
  // No history at all is an error naming the file, not an empty one made.
  testing::ScratchDir empty;
  Result<std::unique_ptr<HistoryStore>> none =
      HistoryStore::Open(empty.path(), HistoryStore::Access::kRead);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("history.sqlite"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(empty.path() / "history.sqlite"));
}

}  // namespace
}  // namespace posewatch
