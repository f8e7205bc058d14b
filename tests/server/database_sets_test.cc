#include "server/database/database_sets.h"

#include <algorithm>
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

std::shared_ptr<const MotionDatabase> Await(DatabaseSets& sets, const SensorSet& set) {
  for (int i = 0; i < 600; ++i) {
    if (std::shared_ptr<const MotionDatabase> db = sets.Get(set)) return db;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return nullptr;
}

class DatabaseSetsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    params_.features = FeatureSet::kAccOri;
    Result<OpenedDatabase> base = OpenDatabase({MocapDir() / "xia"}, params_, SkeletonDir(), "-");
    ASSERT_TRUE(base.ok()) << base.error().message;
    base_ = new OpenedDatabase(std::move(*base));
  }
  static void TearDownTestSuite() {
    delete base_;
    base_ = nullptr;
  }
  std::unique_ptr<DatabaseSets> Sets(size_t max_sets, double spacing) {
    return std::make_unique<DatabaseSets>(
        base_->db, DatabaseSource{{MocapDir() / "xia"}, params_, SkeletonDir(), "-"},
        [this](const std::string& line) {
          std::lock_guard lock(mutex_);
          log_.push_back(line);
        },
        max_sets, spacing);
  }
  bool Logged(const std::string& what) {
    std::lock_guard lock(mutex_);
    return std::any_of(log_.begin(), log_.end(),
                       [&](const std::string& l) { return l.find(what) != std::string::npos; });
  }

  static inline DatabaseParams params_;
  static inline OpenedDatabase* base_ = nullptr;
  std::mutex mutex_;
  std::vector<std::string> log_;
  const SensorSet four_ = ParseSensorSet("left_wrist+right_wrist+chest+waist").value();
  const SensorSet two_ = ParseSensorSet("2").value();
};

TEST_F(DatabaseSetsTest, AnotherSetGetsItsOwnDatabaseAndOnlySoManyAreHeld) {
  std::unique_ptr<DatabaseSets> sets = Sets(/*max_sets=*/1, /*spacing=*/0);
  EXPECT_EQ(sets->Get(ParseSensorSet("5").value()).get(), &base_->db);
  EXPECT_EQ(sets->Get(four_), nullptr) << "made on its own thread";
  EXPECT_EQ(sets->Get(two_), nullptr) << "one at a time";
  std::shared_ptr<const MotionDatabase> db = Await(*sets, four_);
  ASSERT_NE(db, nullptr);
  EXPECT_EQ(db->layout.sensors.name, four_.name);
  EXPECT_EQ(db->frame_count, base_->db.frame_count);
  EXPECT_EQ(sets->Get(four_), db) << "kept";
  // Its place is held while a take uses it: another set waits, not for good.
  bool never = false;
  EXPECT_EQ(sets->Get(two_, &never), nullptr);
  EXPECT_TRUE(never);
  EXPECT_TRUE(Logged("no database for it now (1 other sets are in use)"));
  // Let go, its place goes to the other set; asked again, it is made again.
  db.reset();
  std::shared_ptr<const MotionDatabase> other = Await(*sets, two_);
  ASSERT_NE(other, nullptr);
  EXPECT_EQ(other->layout.sensors.name, two_.name);
  EXPECT_TRUE(Logged("sensor set " + four_.name + ": database let go"));
  EXPECT_EQ(sets->Get(four_, &never), nullptr);
  EXPECT_TRUE(never) << "the other set is in use";
  other.reset();
  EXPECT_NE(Await(*sets, four_), nullptr);
}

// A node asking for set after set gets one made every so often, not one
// core busy making them for the other patients' reconstruction.
TEST_F(DatabaseSetsTest, NewSetsAreMadeOneEverySoOften) {
  std::unique_ptr<DatabaseSets> sets = Sets(/*max_sets=*/4, /*spacing=*/30);
  ASSERT_NE(Await(*sets, four_), nullptr);
  bool never = true;
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(sets->Get(two_, &never), nullptr);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_FALSE(never) << "waiting is not never";
  EXPECT_FALSE(Logged("sensor set " + two_.name + ": database")) << "made within the spacing";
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
