#include "viewer/view/replay_control.h"

#include <gtest/gtest.h>

#include "common/bvh/bvh_reader.h"
#include "tests/support/test_paths.h"
#include "viewer/view/frame_source.h"

namespace posewatch {
namespace {

TEST(ReplayControl, KeysSeekWithinTheReplayAndKeepTheSpeedInRange) {
  ReplayState s{10, 60, 1, false};
  EXPECT_DOUBLE_EQ(Apply(s, ReplayKey::kBack).time, 5);
  EXPECT_DOUBLE_EQ(
      Apply(Apply(Apply(s, ReplayKey::kBack), ReplayKey::kBack), ReplayKey::kBack).time, 0);
  EXPECT_DOUBLE_EQ(Apply({58, 60, 1, false}, ReplayKey::kForward).time, 60);
  ReplayState fast = s;
  for (int i = 0; i < 10; ++i) fast = Apply(fast, ReplayKey::kFaster);
  EXPECT_DOUBLE_EQ(fast.speed, 16);
  ReplayState slow = s;
  for (int i = 0; i < 10; ++i) slow = Apply(slow, ReplayKey::kSlower);
  EXPECT_DOUBLE_EQ(slow.speed, 1.0 / 16);
  EXPECT_TRUE(Apply(s, ReplayKey::kPause).paused);
}

TEST(ReplayControl, TheEndPausesAndSpaceStartsAgain) {
  ReplayState s{59, 60, 2, false};
  EXPECT_FALSE(Advance(&s, 0.5));
  EXPECT_DOUBLE_EQ(s.time, 59.5);
  EXPECT_TRUE(Advance(&s, 1));
  EXPECT_DOUBLE_EQ(s.time, 60);
  EXPECT_TRUE(s.paused);
  EXPECT_FALSE(Advance(&s, 1));  // paused: stays
  s = Apply(s, ReplayKey::kPause);
  EXPECT_FALSE(s.paused);
  EXPECT_DOUBLE_EQ(s.time, 0);
  EXPECT_EQ(ReplayLine("x.bvh", {65, 3600, 2, true}),
            "replay x.bvh  0:01:05 / 1:00:00  speed 2x  [paused]");
}

TEST(LocalReplaySource, HeadlessItShowsEveryFrameOnceThenEnds) {
  const std::filesystem::path file = testing::MocapDir() / "xia" / "old_13_000.bvh";
  Result<std::unique_ptr<FrameSource>> source =
      LocalReplaySource(file, testing::SkeletonDir(), 1, {.headless = true});
  ASSERT_TRUE(source.ok()) << source.error().message;
  BodyPose body;
  int shown = 0;
  ViewFrame f;
  for (; shown < 100000; ++shown) {
    f = (*source)->Next(0.5, &body);  // wall time does not count headless
    if (f.ended) break;
  }
  Result<Take> take = ReadBvhFile(file);
  ASSERT_TRUE(take.ok());
  EXPECT_NEAR(shown, take->frame_count, 1);
  // The major bones of cmu31's [humanoid] table, and the crown of the head.
  EXPECT_EQ(body.joints.size(), 23u);
  ASSERT_FALSE(f.lines.lines.empty());
  EXPECT_NE(f.lines.lines[0].first.find("old_13_000.bvh"), std::string::npos);
  EXPECT_NE(f.lines.lines[0].first.find("[paused]"), std::string::npos);
  // Space at the end starts it again.
  (*source)->OnReplayKey(ReplayKey::kPause);
  EXPECT_FALSE((*source)->Next(0, &body).ended);

  Result<std::unique_ptr<FrameSource>> missing =
      LocalReplaySource("nothere.bvh", testing::SkeletonDir(), 1, {});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("nothere.bvh"), std::string::npos);
}

// A person, not a rig: the trunk, head and limbs, thick where a body is,
// with no finger or twist bone; a rig without humanoid names shows whole.
TEST(BodyShape, MajorBonesOnlyWithAPersonsThickness) {
  Result<Take> take = ReadBvhFile(testing::MocapDir() / "xia" / "old_13_000.bvh");
  ASSERT_TRUE(take.ok());
  const Skeleton& sk = take->skeleton;
  std::vector<std::string> humanoid(sk.joints.size());
  const auto name = [&](const char* joint, const char* bone) { humanoid[sk.Find(joint)] = bone; };
  name("Hips", "Hips");
  name("Spine1", "Chest");
  name("Neck", "Neck");
  name("Head", "Head");
  name("LeftUpLeg", "LeftUpperLeg");
  name("LeftLeg", "LeftLowerLeg");
  name("LeftHandIndex1", "LeftIndexProximal");  // a finger: not drawn
  std::vector<glm::dquat> rest(sk.joints.size(), glm::dquat(1, 0, 0, 0));
  BodyShape shape(sk, 0.056444444, humanoid);
  BodyPose body;
  shape.Pose({0, 1, 0}, rest, &body);
  // In the rig's joint order: hips, thigh, shin, chest, neck, head, crown.
  ASSERT_EQ(body.joints.size(), 7u);
  EXPECT_EQ(body.parents[0], -1);
  for (size_t i = 1; i < body.parents.size(); ++i) EXPECT_GE(body.parents[i], 0);
  EXPECT_GT(body.radii[3], 0.1f);  // the chest
  EXPECT_LT(body.radii[2], 0.1f);  // the thigh (ending at the knee), thinner
  EXPECT_EQ(body.parents[3], 0);   // the chest hangs from the hips, LowerBack and Spine folded
  EXPECT_GT(body.joints[6].y, body.joints[5].y + 0.1f);  // the crown, above the head

  BodyShape whole(sk, 0.056444444, {});
  whole.Pose({0, 1, 0}, rest, &body);
  EXPECT_EQ(body.joints.size(), sk.joints.size());
}

}  // namespace
}  // namespace posewatch
