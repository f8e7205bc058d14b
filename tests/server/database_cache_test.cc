#include "server/database/database_cache.h"

#include <fstream>

#include <gtest/gtest.h>

#include "common/util/file_io.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

// A copy of the small collection, so tests can change its files.
class DatabaseCacheTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::filesystem::copy(testing::MocapDir() / "xia", data(),
                          std::filesystem::copy_options::recursive);
  }
  std::filesystem::path data() const { return dir_.path() / "xia"; }
  std::filesystem::path cache() const { return dir_.path() / "cache" / "db.pwdb"; }

  Result<OpenedDatabase> Open(const DatabaseParams& params = {}) {
    return OpenDatabase({data()}, params, testing::SkeletonDir(), cache());
  }
  // Opens once more and expects a rebuild for REASON.
  void ExpectRebuilt(const std::string& reason, const DatabaseParams& params = {}) {
    Result<OpenedDatabase> o = Open(params);
    ASSERT_TRUE(o) << o.error().message;
    EXPECT_FALSE(o->from_cache);
    EXPECT_NE(o->rebuild_reason.find(reason), std::string::npos) << o->rebuild_reason;
    EXPECT_TRUE(o->save_error.empty()) << o->save_error;
    // ... and the rewritten cache is good again.
    Result<OpenedDatabase> again = Open(params);
    ASSERT_TRUE(again);
    EXPECT_TRUE(again->from_cache) << again->rebuild_reason;
  }
  void Rewrite(const std::function<void(std::string*)>& change) {
    Result<std::string> bytes = ReadFile(cache());
    ASSERT_TRUE(bytes);
    change(&*bytes);
    std::ofstream(cache(), std::ios::binary | std::ios::trunc) << *bytes;
  }

  testing::ScratchDir dir_;
};

TEST_F(DatabaseCacheTest, SecondOpenLoadsTheSameDatabase) {
  Result<OpenedDatabase> built = Open();
  ASSERT_TRUE(built) << built.error().message;
  EXPECT_FALSE(built->from_cache);
  EXPECT_NE(built->rebuild_reason.find("no cache"), std::string::npos);
  ASSERT_TRUE(std::filesystem::exists(cache()));
  Result<OpenedDatabase> loaded = Open();
  ASSERT_TRUE(loaded) << loaded.error().message;
  ASSERT_TRUE(loaded->from_cache) << loaded->rebuild_reason;
  const MotionDatabase& a = built->db;
  const MotionDatabase& b = loaded->db;
  EXPECT_TRUE(a.skeleton.SameHierarchy(b.skeleton));
  EXPECT_EQ(a.frame_count, b.frame_count);
  EXPECT_EQ(a.local_rotations, b.local_rotations);
  EXPECT_EQ(a.sensors, b.sensors);
  EXPECT_EQ(a.features, b.features);
  EXPECT_EQ(a.clip_start, b.clip_start);
  // Made on load, not kept: the same mean pose either way.
  ASSERT_EQ(a.mean_pose.size(), static_cast<size_t>(a.joint_count()));
  EXPECT_EQ(a.mean_pose, b.mean_pose);
  EXPECT_EQ(a.mean_height, b.mean_height);
  EXPECT_GT(a.mean_height, 0.5);  // a standing person's hips, mostly
  ASSERT_EQ(a.takes.size(), b.takes.size());
  EXPECT_EQ(a.takes[3].label, b.takes[3].label);
  EXPECT_EQ(a.takes[3].ground_height, b.takes[3].ground_height);
  EXPECT_EQ(b.mapping.name, "cmu31");
  EXPECT_EQ(b.joints.evaluation_joints, a.joints.evaluation_joints);
  const size_t dim = a.search_dim();
  std::vector<int> ia(8), ib(8);
  std::vector<float> da(8), dbb(8);
  for (size_t r = 0; r < a.indexed_frames.size(); r += 37) {
    const std::span<const float> q(a.features.data() + r * dim, dim);
    a.index.Search(q, ia, da);
    b.index.Search(q, ib, dbb);
    EXPECT_EQ(ia, ib);
  }
}

TEST_F(DatabaseCacheTest, ChangedTakeIsStale) {
  ASSERT_TRUE(Open());
  const auto file = data() / "old_13_000.bvh";
  std::filesystem::last_write_time(
      file, std::filesystem::last_write_time(file) + std::chrono::seconds(5));
  ExpectRebuilt("stale: ");
}

TEST_F(DatabaseCacheTest, AddedTakeIsStale) {
  ASSERT_TRUE(Open());
  std::filesystem::copy(data() / "old_13_000.bvh", data() / "old_13_001.bvh");
  ExpectRebuilt("stale: ");
}

TEST_F(DatabaseCacheTest, OtherParametersRebuild) {
  ASSERT_TRUE(Open());
  DatabaseParams p;
  p.clip_length = 15;
  ExpectRebuilt("built with other parameters", p);
}

TEST_F(DatabaseCacheTest, TruncatedCacheIsRebuilt) {
  ASSERT_TRUE(Open());
  Rewrite([](std::string* b) { b->resize(b->size() / 2); });
  ExpectRebuilt("truncated");
}

TEST_F(DatabaseCacheTest, CorruptByteIsDetected) {
  ASSERT_TRUE(Open());
  Rewrite([](std::string* b) { (*b)[b->size() * 2 / 3] ^= 0x40; });
  ExpectRebuilt("checksum mismatch");
}

TEST_F(DatabaseCacheTest, OtherFormatVersionIsRebuilt) {
  ASSERT_TRUE(Open());
  Rewrite([](std::string* b) { (*b)[8] = 99; });  // the version follows the 8-byte magic
  ExpectRebuilt("cache format version 99");
}

// Version 2 had no velocities of the remotes' points: its caches are rebuilt.
TEST_F(DatabaseCacheTest, VersionTwoCacheIsRebuilt) {
  ASSERT_TRUE(Open());
  Rewrite([](std::string* b) { (*b)[8] = 2; });
  ExpectRebuilt("cache format version 2, this build reads 3");
}

TEST_F(DatabaseCacheTest, ForeignFileIsNotACache) {
  std::filesystem::create_directories(cache().parent_path());
  std::ofstream(cache()) << "hello";
  ExpectRebuilt("not a posewatch database cache");
}

TEST_F(DatabaseCacheTest, UnwritableCacheStillOpensTheDatabase) {
  Result<OpenedDatabase> o =
      OpenDatabase({data()}, {}, testing::SkeletonDir(), "/proc/posewatch/db.pwdb");
  ASSERT_TRUE(o) << o.error().message;
  EXPECT_FALSE(o->save_error.empty());
  EXPECT_GT(o->db.frame_count, 0);
}

}  // namespace
}  // namespace posewatch
