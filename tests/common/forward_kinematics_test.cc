#include "common/skeleton/forward_kinematics.h"

#include <gtest/gtest.h>

#include "common/bvh/bvh_reader.h"
#include "common/skeleton/skeleton_mapping.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

const char* kChain =
    "HIERARCHY\n"
    "ROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
    "Yrotation\n"
    " JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Yrotation Xrotation Zrotation\n"
    "  End Site\n  {\n   OFFSET 0 0 5\n  }\n }\n}\n"
    "MOTION\nFrames: 2\nFrame Time: 0.1\n"
    "1 2 3 90 0 0 0 0 0\n"
    "1.5 2 3 0 0 0 45 0 0\n";

GlobalTrack Global(const Take& take) {
  return ComputeGlobalTrack(take.skeleton, ToPoseTrack(take));
}

void ExpectNear(const glm::dvec3& a, const glm::dvec3& b) {
  EXPECT_NEAR(a.x, b.x, 1e-9);
  EXPECT_NEAR(a.y, b.y, 1e-9);
  EXPECT_NEAR(a.z, b.z, 1e-9);
}

TEST(ForwardKinematics, MatchesHandComputedChain) {
  Result<Take> take = ParseBvh(kChain, "chain.bvh");
  ASSERT_TRUE(take) << take.error().message;
  const GlobalTrack g = Global(*take);
  // Frame 0: root at (1,2,3) turned 90 deg about z: the spine's (0,10,0) points along -x.
  ExpectNear(g.Position(0, 0), {1, 2, 3});
  ExpectNear(g.Position(0, 1), {-9, 2, 3});
  ExpectNear(g.Position(0, 2), {-9, 2, 8});  // z is the rotation axis: unchanged
  // Frame 1: spine turned 45 deg about y: the End Site's (0,0,5) swings towards +x.
  const double h = 5 * std::sqrt(0.5);
  ExpectNear(g.Position(1, 1), {1.5, 12, 3});
  ExpectNear(g.Position(1, 2), {1.5 + h, 12, 3 + h});
  const glm::dvec3 x = g.Rotation(1, 2) * glm::dvec3(1, 0, 0);
  ExpectNear(x, {std::sqrt(0.5), 0, -std::sqrt(0.5)});
}

TEST(ForwardKinematics, JobValidatesSizes) {
  Result<Take> take = ParseBvh(kChain, "chain.bvh");
  ASSERT_TRUE(take);
  const PoseTrack track = ToPoseTrack(*take);
  std::vector<glm::dvec3> pos(2);  // one too few
  std::vector<glm::dquat> rot(3);
  ForwardKinematicsJob job{&take->skeleton, track.Rotations(0), track.Translations(0), pos, rot};
  EXPECT_FALSE(job.Validate());
  EXPECT_FALSE(job.Run());
  pos.resize(3);
  job.global_positions = pos;
  EXPECT_TRUE(job.Run());
}

// On real takes: bones keep their length in every frame, and the head is
// above the feet (the world is Y-up in all three collections).
TEST(ForwardKinematics, RealCollectionsKeepBoneLengths) {
  Result<std::vector<SkeletonMapping>> mappings = LoadMappings(testing::SkeletonDir());
  ASSERT_TRUE(mappings) << mappings.error().message;
  for (const char* file : {"xia/neutral_01_000.bvh", "cmu-cc/007_02.bvh", "cmu-cc/002_01.bvh",
                           "bandai/dataset-2/dataset-2_walk_elderly_001.bvh"}) {
    Result<Take> take = ReadBvhFile(testing::MocapDir() / file);
    ASSERT_TRUE(take) << take.error().message;
    const Skeleton& s = take->skeleton;
    const GlobalTrack g = Global(*take);
    for (size_t j = 1; j < s.joints.size(); ++j) {
      if (!s.joints[j].channels.empty() && !IsRotation(s.joints[j].channels[0])) continue;
      const double bone = glm::length(s.joints[j].offset);
      for (int f = 0; f < take->frame_count; f += 7) {
        ASSERT_NEAR(glm::length(g.Position(f, j) - g.Position(f, s.joints[j].parent)), bone,
                    1e-6 * std::max(1.0, bone))
            << file << " joint " << s.joints[j].name << " frame " << f;
      }
    }
    Result<const SkeletonMapping*> m = FindMapping(*mappings, s, file);
    ASSERT_TRUE(m) << m.error().message;
    const int head = s.Find((*m)->evaluation_joints[4]);
    const int foot = s.Find((*m)->left_foot);
    double above = 0;
    for (int f = 0; f < take->frame_count; ++f)
      above += g.Position(f, head).y - g.Position(f, foot).y;
    EXPECT_GT(above / take->frame_count * (*m)->metres_per_unit, 1.0) << file;
  }
}

// A take with an extra scene root (RL_BoneRoot) re-rooted at the body's hip
// keeps every joint where it was.
TEST(ForwardKinematics, RerootKeepsWorldPositions) {
  Result<Take> take = ReadBvhFile(testing::MocapDir() / "cmu-cc/002_01.bvh");
  ASSERT_TRUE(take) << take.error().message;
  ASSERT_EQ(take->skeleton.joints[0].name, "RL_BoneRoot");
  Result<Take> rerooted = Reroot(*take, "CC_Base_Hip");
  ASSERT_TRUE(rerooted) << rerooted.error().message;
  EXPECT_EQ(rerooted->skeleton.joints[0].name, "CC_Base_Hip");
  EXPECT_EQ(rerooted->skeleton.joints.size(), take->skeleton.joints.size() - 1);
  const GlobalTrack a = Global(*take);
  const GlobalTrack b = Global(*rerooted);
  for (int f = 0; f < take->frame_count; f += 5) {
    for (size_t j = 1; j < take->skeleton.joints.size(); ++j) {
      ASSERT_LT(
          glm::length(a.Position(f, static_cast<int>(j)) - b.Position(f, static_cast<int>(j) - 1)),
          1e-6);
    }
  }
  // The same hierarchy as the takes rooted at the hip already.
  Result<Take> other = ReadBvhFile(testing::MocapDir() / "cmu-cc/007_02.bvh");
  ASSERT_TRUE(other);
  EXPECT_TRUE(rerooted->skeleton.SameHierarchy(other->skeleton));
}

}  // namespace
}  // namespace posewatch
