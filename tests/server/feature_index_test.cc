#include "server/search/feature_index.h"

#include <algorithm>
#include <numeric>
#include <random>

#include <gtest/gtest.h>

#include "common/motion/prepared_take.h"
#include "common/sensors/virtual_sensors.h"
#include "server/database/database_cache.h"
#include "server/features/features.h"
#include "tests/support/cmu_database.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

// Queries as live ones are: takes resimulated through the wiimote
// noise model, their features projected like the database's.
std::vector<std::vector<float>> Queries(const MotionDatabase& db, int n) {
  Result<std::vector<SkeletonMapping>> mappings = LoadMappings(testing::SkeletonDir());
  std::vector<std::vector<float>> out;
  std::vector<float> raw(db.layout.Dimension());
  for (size_t t = 0; out.size() < static_cast<size_t>(n); t = (t + 7) % db.takes.size()) {
    Result<PreparedTake> take = PrepareTake(db.takes[t].file, *mappings, db.params.rate);
    EXPECT_TRUE(take);
    SensorTrack sensors =
        ComputeVirtualSensors(take->global, db.params.rate, take->joints, *take->mapping);
    ApplyNoise(NoiseModel::kWiimote, t, take->mapping->up, &sensors);
    for (int f = db.layout.window + 20;
         f < sensors.frame_count && out.size() < static_cast<size_t>(n); f += 37) {
      ComputeTrackFeature(db.layout, sensors, f, raw);
      std::vector<float> q(db.search_dim());
      db.projection.Apply(raw, q);
      out.push_back(q);
    }
  }
  return out;
}

// The default search is the same from every build, so that one seed gives
// one set of numbers (Debian's FLANN seeds its randomised forest from
// std::random_device: two builds of it search differently).
TEST(FeatureIndex, TheDefaultIndexIsTheSameFromEveryBuild) {
  const MotionDatabase& db = testing::CmuDatabase();
  EXPECT_TRUE(DatabaseParams{}.index.exact);
  FeatureIndex again;
  ASSERT_TRUE(again.Build(db.features.data(), db.indexed_frames.size(), db.search_dim(),
                          DatabaseParams{}.index));
  Result<std::string> a = db.index.Serialize(), b = again.Serialize();
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(*a == *b) << "two builds of the default index differ";
}

TEST(FeatureIndex, ExactIndexEqualsBruteForceOnARealDatabase) {
  const MotionDatabase& db = testing::CmuDatabase();
  const size_t dim = db.search_dim();
  constexpr int K = 16;
  std::vector<int> idx(K);
  std::vector<float> dist(K);
  for (const std::vector<float>& q : Queries(db, 50)) {
    ASSERT_EQ(db.index.Search(q, idx, dist), K);
    const std::vector<int> expected =
        ExactNeighbours(db.features.data(), db.indexed_frames.size(), dim, q, K);
    EXPECT_EQ(idx, expected);
    EXPECT_TRUE(std::is_sorted(dist.begin(), dist.end()));
  }
}

// The randomised forest (posewatch-db --approximate) finds most exact
// neighbours (the benchmark measures the figures on the large collection).
TEST(FeatureIndex, TheApproximateForestFindsMostExactNeighbours) {
  const MotionDatabase& db = testing::CmuDatabase();
  const size_t dim = db.search_dim();
  FeatureIndex forest;
  IndexParams approximate;
  approximate.exact = false;
  ASSERT_TRUE(forest.Build(db.features.data(), db.indexed_frames.size(), dim, approximate));
  constexpr int K = 16;
  std::vector<int> idx(K);
  std::vector<float> dist(K);
  int found = 0, total = 0;
  for (const std::vector<float>& q : Queries(db, 100)) {
    forest.Search(q, idx, dist);
    const std::vector<int> exact =
        ExactNeighbours(db.features.data(), db.indexed_frames.size(), dim, q, K);
    for (int i : idx) found += std::find(exact.begin(), exact.end(), i) != exact.end();
    total += K;
  }
  // cmu-cc is small and varied: about 0.8 here, against 0.96 on bandai.
  EXPECT_GT(static_cast<double>(found) / total, 0.75);
}

TEST(FeatureIndex, SerialisedIndexAnswersTheSame) {
  const MotionDatabase& db = testing::CmuDatabase();
  Result<std::string> bytes = db.index.Serialize();
  ASSERT_TRUE(bytes) << bytes.error().message;
  FeatureIndex loaded;
  const size_t dim = db.search_dim();
  ASSERT_TRUE(loaded.Deserialize(*bytes, db.features.data(), db.indexed_frames.size(), dim,
                                 db.index.params()));
  std::vector<int> a(8), b(8);
  std::vector<float> da(8), dbb(8);
  for (const std::vector<float>& q : Queries(db, 10)) {
    db.index.Search(q, a, da);
    loaded.Search(q, b, dbb);
    EXPECT_EQ(a, b);
  }
  // A saved index for other data is refused, not trusted.
  FeatureIndex wrong;
  EXPECT_FALSE(wrong.Deserialize(*bytes, db.features.data(), db.indexed_frames.size() - 1, dim,
                                 db.index.params()));
}

TEST(FeatureIndex, EmptyDataIsAnError) {
  FeatureIndex index;
  EXPECT_FALSE(index.Build(nullptr, 0, 4, IndexParams{}));
  std::vector<int> idx(3);
  std::vector<float> d(3);
  std::vector<float> q(4);
  EXPECT_EQ(index.Search(q, idx, d), 0);
}

}  // namespace
}  // namespace posewatch
