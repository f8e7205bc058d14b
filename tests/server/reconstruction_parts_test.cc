#include <cmath>

#include <gtest/gtest.h>

#include "common/math/rotation.h"
#include "server/reconstruction/action_labeler.h"
#include "server/reconstruction/lazy_neighborhood_graph.h"
#include "server/reconstruction/pose_blend.h"
#include "server/reconstruction/sensor_aligner.h"
#include "server/reconstruction/temporal_filter.h"

namespace posewatch {
namespace {

// A hand-worked graph: M = 2 columns, K = 2, frames joined when 1-3 apart.
TEST(LazyNeighborhoodGraph, MatchesHandWorkedExample) {
  LazyNeighborhoodGraph g(2, 2, 3);
  const int f1[] = {10, 50}, t1[] = {0, 1};
  const float d1[] = {1, 2};
  g.Update(f1, t1, d1);
  ASSERT_EQ(g.Newest().size(), 2u);
  EXPECT_FLOAT_EQ(g.Newest()[0].path_cost, 1);
  // 11 follows 10 (cost 1 + 3); 80 follows nothing (50 is 30 frames back):
  // it pays its own 1 plus the worst of the column it skipped, 2.
  const int f2[] = {11, 80}, t2[] = {0, 1};
  const float d2[] = {3, 1};
  g.Update(f2, t2, d2);
  EXPECT_FLOAT_EQ(g.Newest()[0].path_cost, 4);
  EXPECT_EQ(g.Newest()[0].path_length, 2);
  EXPECT_FLOAT_EQ(g.Newest()[1].path_cost, 3);
  EXPECT_EQ(g.Newest()[1].path_length, 1);
  // The window slides: the first column leaves, 12 extends 11's path (3 + 1).
  const int f3[] = {12, 13}, t3[] = {0, 2};
  const float d3[] = {1, 0.5f};
  g.Update(f3, t3, d3);
  EXPECT_FLOAT_EQ(g.Newest()[0].path_cost, 4);
  EXPECT_EQ(g.Newest()[0].path_length, 2);
  // 13 is in another take: a fresh start, 0.5 + the worst of column 2 (3).
  EXPECT_FLOAT_EQ(g.Newest()[1].path_cost, 3.5f);
  EXPECT_EQ(g.Newest()[1].frame, 13);
}

TEST(PathWeights, FollowEquationOne) {
  const float costs[] = {1, 2, 3};
  float w[3];
  PathWeights(costs, w);
  EXPECT_FLOAT_EQ(w[0], 2.0f / 3);
  EXPECT_FLOAT_EQ(w[1], 1.0f / 3);
  EXPECT_FLOAT_EQ(w[2], 0);
  const float same[] = {2, 2};
  float e[2];
  PathWeights(same, e);
  EXPECT_FLOAT_EQ(e[0], 0.5f);
  EXPECT_FLOAT_EQ(e[1], 0.5f);
}

TEST(PoseBlend, SimilarityWeightsSumToOneWithBestAtThreeQuarters) {
  const double d[] = {0, 1, 2, 4};
  double w[4];
  SimilarityWeights(d, 0, 0.75, w);
  EXPECT_DOUBLE_EQ(w[0], 0.75);
  EXPECT_NEAR(w[0] + w[1] + w[2] + w[3], 1.0, 1e-12);
  // 1/(4 d^2): the nearer candidate weighs more.
  EXPECT_NEAR(w[1] / w[2], 4.0, 1e-9);
  const double one[] = {0};
  double w1[1];
  SimilarityWeights(one, 0, 0.75, w1);
  EXPECT_DOUBLE_EQ(w1[0], 1.0);
}

TEST(PoseBlend, BlendOfIdenticalPosesIsThatPose) {
  const std::vector<glm::dquat> pose = {glm::angleAxis(0.3, glm::dvec3(1, 0, 0)),
                                        -glm::angleAxis(2.0, glm::normalize(glm::dvec3(0, 1, 1)))};
  std::vector<glm::dquat> flipped = {-pose[0], -pose[1]};  // the same rotations
  const std::span<const glm::dquat> poses[] = {pose, flipped, pose};
  const double w[] = {0.5, 0.25, 0.25};
  std::vector<glm::dquat> out(2);
  BlendRotations(poses, w, out);
  for (int j = 0; j < 2; ++j) EXPECT_LT(AngleBetween(out[j], pose[j]), 1e-9);
}

TEST(PoseBlend, EqualBlendOfTwoTurnsIsHalfway) {
  const glm::dvec3 axis(0, 0, 1);
  const glm::dquat q[] = {glm::angleAxis(0.0, axis), glm::angleAxis(1.0, axis)};
  const double w[] = {0.5, 0.5};
  EXPECT_LT(AngleBetween(BlendRotation(q, w), glm::angleAxis(0.5, axis)), 1e-9);
}

TEST(PoseBlend, CarryOnFollowsTheCandidatesMotionAndThenTheirBlend) {
  const glm::dvec3 axis = glm::normalize(glm::dvec3(1, 2, 0));
  const glm::dquat before = glm::angleAxis(0.4, axis), now = glm::angleAxis(0.5, axis);
  const glm::dvec3 step = LogMap(glm::inverse(before) * now);
  // On track: moved on as the candidates moved, whatever the gain.
  for (double gain : {0.2, 0.5, 1.0}) {
    EXPECT_LT(AngleBetween(CarryOn(before, step, now, gain), now), 1e-9);
  }
  // Off track: closes GAIN of the gap to the blend per frame.
  const glm::dquat off = glm::angleAxis(0.1, axis);
  const glm::dquat out = CarryOn(off, step, now, 0.5);
  EXPECT_NEAR(AngleBetween(out, now), 0.5 * AngleBetween(off * ExpMap(step), now), 1e-9);
  EXPECT_LT(AngleBetween(CarryOn(off, step, now, 1.0), now), 1e-9);
  // A gap of 0.3 rad under a full gap of 0.6: half the gain; over one of
  // 0.2: all of it. One of 0.01 rad: the least.
  const double gap = AngleBetween(off * ExpMap(step), now);
  ASSERT_NEAR(gap, 0.3, 1e-9);
  EXPECT_NEAR(AngleBetween(CarryOn(off, step, now, 0.5, 0.6), now), 0.75 * gap, 1e-9);
  EXPECT_NEAR(AngleBetween(CarryOn(off, step, now, 0.5, 0.2), now), 0.5 * gap, 1e-9);
  const glm::dquat near = glm::angleAxis(0.39, axis);
  EXPECT_NEAR(AngleBetween(CarryOn(near, step, now, 0.5, 0.4), now),
              (1 - 0.5 * kSmallGapGain) * 0.01, 1e-9);
}

TEST(TemporalFilter, ImpulseResponseIsTheKernel) {
  TemporalFilter filter(1, true);
  EXPECT_EQ(filter.latency(), 3);
  PoseFrame in, out;
  in.rotations = {glm::dquat(1, 0, 0, 0)};
  out.rotations.resize(1);
  std::vector<double> response;
  const int n = 13;
  for (int i = 0; i < n; ++i) {
    in.root_position = glm::dvec3(i == 6 ? 1.0 : 0.0, 0, 0);
    in.time = i;
    if (filter.Push(in, &out)) response.push_back(out.root_position.x);
  }
  while (filter.Flush(&out)) response.push_back(out.root_position.x);
  ASSERT_EQ(response.size(), static_cast<size_t>(n));  // every pose comes out once
  const std::array<double, 7> taps = NormalisedTaps();
  for (int i = 0; i < n; ++i) {
    const double expected = (i >= 3 && i <= 9) ? taps[9 - i] : 0.0;
    EXPECT_NEAR(response[i], expected, 1e-12) << i;
  }
  double sum = 0;
  for (int k = 0; k < 7; ++k) {
    sum += taps[k];
    EXPECT_NEAR(taps[k], kThesisTaps[k] / 1.001, 1e-12);
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
}

TEST(TemporalFilter, DisabledPassesPosesStraightThrough) {
  TemporalFilter filter(1, false);
  PoseFrame in, out;
  in.rotations = {glm::dquat(1, 0, 0, 0)};
  in.root_position = glm::dvec3(3, 2, 1);
  ASSERT_TRUE(filter.Push(in, &out));
  EXPECT_EQ(out.root_position, in.root_position);
  EXPECT_FALSE(filter.Flush(&out));
}

TEST(SensorAligner, AveragesAHundredHertzStreamIntoDatabaseFrames) {
  SensorAligner aligner(30);
  std::vector<AlignedFrame> out;
  SensorInput in;
  in.present.set();
  for (int i = 0; i <= 100; ++i) {
    in.time = i / 100.0;
    for (int s = 0; s < kSensorSiteCount; ++s) in.readings[s].accel = glm::dvec3(i, 0, 0);
    if (i >= 50) in.present.reset(static_cast<int>(SensorSite::kChest));
    aligner.Push(in, [&](const AlignedFrame& f) { out.push_back(f); });
  }
  // Ticks at 0, 1/30, ..., 1 s.
  ASSERT_EQ(out.size(), 31u);
  for (size_t k = 0; k < out.size(); ++k) EXPECT_NEAR(out[k].time, k / 30.0, 1e-9);
  // The second tick averages the samples in (0, 1/30]: 1, 2, 3 -> 2.
  EXPECT_NEAR(out[1].readings[0].accel.x, 2.0, 1e-9);
  EXPECT_TRUE(out[10].present[static_cast<int>(SensorSite::kChest)]);
  // A silent site is flagged and keeps its last reading.
  EXPECT_FALSE(out[20].present[static_cast<int>(SensorSite::kChest)]);
  EXPECT_NEAR(out[20].readings[static_cast<int>(SensorSite::kChest)].accel.x,
              out[16].readings[static_cast<int>(SensorSite::kChest)].accel.x, 1e-9);
  EXPECT_TRUE(out[20].present[static_cast<int>(SensorSite::kLeftWrist)]);
}

TEST(ActionLabeler, OneOddFrameDoesNotFlipTheLabel) {
  ActionLabeler labeler(3, 10);
  const double w[] = {1.0};
  const int walk[] = {1}, sit[] = {2};
  for (int i = 0; i < 20; ++i) labeler.Vote(walk, w);
  labeler.Vote(sit, w);
  EXPECT_EQ(labeler.label(), 1);
  EXPECT_GT(labeler.confidence(), 0.8f);
  for (int i = 0; i < 30; ++i) labeler.Vote(sit, w);
  EXPECT_EQ(labeler.label(), 2);
}

}  // namespace
}  // namespace posewatch
