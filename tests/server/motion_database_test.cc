#include <algorithm>
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "common/bvh/bvh_reader.h"
#include "common/bvh/bvh_writer.h"
#include "server/database/database_builder.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

std::vector<SkeletonMapping> Mappings() {
  Result<std::vector<SkeletonMapping>> m = LoadMappings(testing::SkeletonDir());
  EXPECT_TRUE(m) << m.error().message;
  return m ? *m : std::vector<SkeletonMapping>{};
}

Result<MotionDatabase> Build(const std::vector<std::filesystem::path>& folders,
                             const DatabaseParams& params = {}) {
  return BuildDatabase(folders, params, Mappings());
}

TEST(MotionDatabase, BuildsFromARealCollection) {
  Result<MotionDatabase> db = Build({testing::MocapDir() / "cmu-cc"});
  ASSERT_TRUE(db) << db.error().message;
  EXPECT_EQ(db->mapping.name, "cc-base");
  EXPECT_EQ(db->takes.size(), 55u);  // the three RL_BoneRoot takes included, re-rooted
  const size_t f = db->frame_count;
  EXPECT_EQ(db->frame_take.size(), f);
  EXPECT_EQ(db->local_rotations.size(), 4 * f * db->skeleton.joints.size());
  EXPECT_EQ(db->sensors.size(), f * kSensorFloats * kSensorSiteCount);
  EXPECT_EQ(db->features.size(), db->indexed_frames.size() * db->search_dim());
  EXPECT_EQ(db->layout.Dimension(), 5 * 3 * 4);
  EXPECT_EQ(db->search_dim(), 24);
  // 60 fps takes at 30 Hz: about half the source frames, fewer once still ones are dropped.
  int source = 0;
  for (const DatabaseTake& t : db->takes) source += t.source_frames;
  EXPECT_LT(f, source / 2 + 55);
  EXPECT_GT(f, source / 3);
  // Labels come from cmu_descriptions.csv.
  for (const DatabaseTake& t : db->takes) {
    if (t.file.ends_with("002_03.bvh")) {
      EXPECT_EQ(t.label, "run");
    }
    if (t.file.ends_with("005_02.bvh")) {
      EXPECT_EQ(t.label, "dance");
    }
  }
  // Clips: n consecutive frames of one take.
  for (int32_t start : db->clip_start) {
    ASSERT_LE(start + db->params.clip_length, db->frame_count);
    EXPECT_EQ(db->frame_take[start], db->frame_take[start + db->params.clip_length - 1]);
  }
  // Static pose reads about 1 g in the chest accelerometer on average.
  double g = 0;
  for (size_t i = 0; i < f; ++i) {
    const float* s =
        &db->sensors[(i * kSensorSiteCount + static_cast<int>(SensorSite::kChest)) * kSensorFloats];
    g += std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
  }
  EXPECT_NEAR(g / f, 9.81, 1.5);
  // The ankle remote rides the shin 80% of the way down to the foot: on a
  // rigid bone its velocity is that far between the knee's and the ankle's.
  const auto eval_index = [&](const char* name) {
    const auto& e = db->joints.evaluation_joints;
    return static_cast<int>(std::find(e.begin(), e.end(), db->skeleton.Find(name)) - e.begin());
  };
  const int knee = eval_index("CC_Base_L_Calf"), ankle = eval_index("CC_Base_L_Foot");
  const size_t E = db->joints.evaluation_joints.size();
  ASSERT_LT(static_cast<size_t>(std::max(knee, ankle)), E);
  double off = 0, moving = 0;
  for (size_t i = 0; i < f; ++i) {
    const glm::dvec3 vk = db->Vec(db->joint_velocities, i * E + knee);
    const glm::dvec3 va = db->Vec(db->joint_velocities, i * E + ankle);
    const glm::dvec3 v = db->SiteVelocity(static_cast<int>(i), SensorSite::kLeftAnkle);
    off = std::max(off, glm::length(v - (vk + 0.8 * (va - vk))));
    moving = std::max(moving, glm::length(v));
    EXPECT_EQ(db->SiteVelocity(static_cast<int>(i), SensorSite::kWaist), glm::dvec3(0.0));
  }
  EXPECT_LT(off, 1e-3);  // m/s, float storage
  EXPECT_GT(moving, 1.0);
  // The ground is estimated per take: root height is that of standing hips.
  double h = 0;
  for (float x : db->root_height) h += x;
  EXPECT_NEAR(h / f, 0.9, 0.25);
}

// A take that stands still for a second, then moves: the still frames go.
TEST(MotionDatabase, DropsRedundantFrames) {
  testing::ScratchDir dir;
  Result<Take> take = ReadBvhFile(testing::MocapDir() / "xia/old_13_000.bvh");
  ASSERT_TRUE(take);
  Take still = *take;
  const int hold = 120;  // one second at 120 fps
  still.frame_count += hold;
  std::vector<double> values;
  for (int f = 0; f < hold; ++f)
    values.insert(values.end(), take->Frame(0).begin(), take->Frame(0).end());
  values.insert(values.end(), take->values.begin(), take->values.end());
  still.values = values;
  ASSERT_TRUE(WriteBvhFile(dir.path() / "still.bvh", still));
  ASSERT_TRUE(WriteBvhFile(dir.path() / "moving.bvh", *take));

  Result<MotionDatabase> db = Build({dir.path()});
  ASSERT_TRUE(db) << db.error().message;
  ASSERT_EQ(db->takes.size(), 2u);
  const DatabaseTake& moving = db->takes[0];
  const DatabaseTake& held = db->takes[1];
  ASSERT_TRUE(held.file.ends_with("still.bvh"));
  // The second of standing still adds about 30 frames at 30 Hz; all but one are dropped.
  EXPECT_LE(held.frame_count, moving.frame_count + 2);
  DatabaseParams keep_all;
  keep_all.redundant_threshold_cm = 0;
  Result<MotionDatabase> all = Build({dir.path()}, keep_all);
  ASSERT_TRUE(all);
  EXPECT_GE(all->takes[1].frame_count, all->takes[0].frame_count + 29);
}

TEST(MotionDatabase, MixedSkeletonsNameTheOddFile) {
  testing::ScratchDir dir;
  std::filesystem::create_directories(dir.path() / "a");
  std::filesystem::copy(testing::MocapDir() / "xia/old_13_000.bvh", dir.path() / "a/1.bvh");
  std::filesystem::copy(testing::MocapDir() / "cmu-cc/002_03.bvh", dir.path() / "a/2.bvh");
  Result<MotionDatabase> db = Build({dir.path()});
  ASSERT_FALSE(db);
  EXPECT_NE(db.error().message.find("2.bvh: its skeleton differs from"), std::string::npos)
      << db.error().message;
}

TEST(MotionDatabase, BadInputsAreClearErrors) {
  testing::ScratchDir dir;
  EXPECT_EQ(Build({dir.path()}).error().message, "no .bvh files in the database folders");
  EXPECT_NE(Build({dir.path() / "missing"}).error().message.find("no such file or folder"),
            std::string::npos);
  std::ofstream(dir.path() / "broken.bvh") << "HIERARCHY\nROOT Hips\n{\n";
  const std::string message = Build({dir.path()}).error().message;
  EXPECT_NE(message.find("broken.bvh:4: unbalanced braces"), std::string::npos) << message;
  DatabaseParams bad;
  bad.sensors = "3";
  EXPECT_NE(
      Build({testing::MocapDir() / "xia"}, bad).error().message.find("unknown sensor set '3'"),
      std::string::npos);
}

TEST(MotionDatabase, EverySensorAndFeatureSetBuilds) {
  for (std::string_view set : SensorSetNames()) {
    for (FeatureSet features : {FeatureSet::kAcc, FeatureSet::kAccGyro, FeatureSet::kAccOri}) {
      DatabaseParams p;
      p.sensors = set;
      p.features = features;
      Result<MotionDatabase> db = Build({testing::MocapDir() / "xia"}, p);
      ASSERT_TRUE(db) << db.error().message;
      EXPECT_EQ(db->features.size(), db->indexed_frames.size() * db->search_dim());
      for (float x : db->features) ASSERT_TRUE(std::isfinite(x));
    }
  }
}

}  // namespace
}  // namespace posewatch
