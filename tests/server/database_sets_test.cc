#include "server/database/database_sets.h"

#include <chrono>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>

#include "server/database/database_cache.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

using testing::MocapDir;
using testing::SkeletonDir;

const MotionDatabase* Await(DatabaseSets& sets, const SensorSet& set) {
  for (int i = 0; i < 600; ++i) {
    if (const MotionDatabase* db = sets.Get(set)) return db;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return nullptr;
}

TEST(DatabaseSets, AnotherSetGetsItsOwnDatabaseAndOnlySoManyAreMade) {
  DatabaseParams params;
  params.features = FeatureSet::kAccOri;
  Result<OpenedDatabase> base = OpenDatabase({MocapDir() / "xia"}, params, SkeletonDir(), "-");
  ASSERT_TRUE(base.ok()) << base.error().message;
  std::mutex mutex;
  std::vector<std::string> log;
  DatabaseSets sets(
      base->db, {{MocapDir() / "xia"}, params, SkeletonDir(), "-"},
      [&](const std::string& line) {
        std::lock_guard lock(mutex);
        log.push_back(line);
      },
      /*max_sets=*/1);
  EXPECT_EQ(sets.Get(ParseSensorSet("5").value()), &base->db);
  const SensorSet four = ParseSensorSet("left_wrist+right_wrist+chest+waist").value();
  EXPECT_EQ(sets.Get(four), nullptr) << "made on its own thread";
  const SensorSet other = ParseSensorSet("2").value();
  EXPECT_EQ(sets.Get(other), nullptr) << "one at a time";
  const MotionDatabase* db = Await(sets, four);
  ASSERT_NE(db, nullptr);
  EXPECT_EQ(db->layout.sensors.name, four.name);
  EXPECT_EQ(db->frame_count, base->db.frame_count);
  EXPECT_EQ(sets.Get(four), db) << "kept";
  EXPECT_EQ(sets.Get(other), nullptr) << "beyond the limit";
  std::lock_guard lock(mutex);
  bool refused = false;
  for (const std::string& line : log)
    refused |= line.find("1 other sets are held already") != std::string::npos;
  EXPECT_TRUE(refused);
}

TEST(DatabaseSets, SetsAreNamedByTheirSites) {
  EXPECT_EQ(SensorSetForSites({SensorSite::kChest, SensorSite::kLeftWrist, SensorSite::kRightWrist,
                               SensorSite::kLeftAnkle, SensorSite::kRightAnkle})
                .name,
            "5");
  const SensorSet s = SensorSetForSites({SensorSite::kWaist, SensorSite::kLeftWrist});
  EXPECT_EQ(s.name, "left_wrist+waist");
  EXPECT_FALSE(s.chest_orientation);
  EXPECT_EQ(ParseSensorSet("waist+left_wrist")->name, "left_wrist+waist");
  EXPECT_EQ(ParseSensorSet("waist")->sites, std::vector<SensorSite>{SensorSite::kWaist});
  EXPECT_EQ(SensorSetForSites({SensorSite::kWaist}).name, "waist");
  EXPECT_FALSE(ParseSensorSet("waist+waist").ok());
  EXPECT_FALSE(ParseSensorSet("waist+elbow").ok());
}

}  // namespace
}  // namespace posewatch
