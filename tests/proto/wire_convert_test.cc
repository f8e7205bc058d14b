#include "proto/wire_convert.h"

#include <gtest/gtest.h>

#include "common/bvh/bvh_reader.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

wire::SensorSample GoodSample() {
  wire::SensorSample s;
  s.set_site(4);
  s.set_sequence(1);
  SensorReading r;
  r.accel = {0, 9.81, 0};
  r.orientation = glm::angleAxis(0.3, glm::dvec3(0, 1, 0));
  ReadingToWire(r, &s);
  return s;
}

TEST(WireConvert, SampleValidationNamesTheField) {
  EXPECT_TRUE(ValidateSample(GoodSample()).ok());
  auto expect = [](wire::SensorSample s, const std::string& what) {
    Status st = ValidateSample(s);
    ASSERT_FALSE(st.ok()) << what;
    EXPECT_NE(st.error().message.find(what), std::string::npos) << st.error().message;
  };
  wire::SensorSample s = GoodSample();
  s.set_site(12);
  expect(s, "site");
  s = GoodSample();
  s.set_sequence(0);
  expect(s, "sequence");
  s = GoodSample();
  s.mutable_accel()->set_x(std::numeric_limits<float>::quiet_NaN());
  expect(s, "accel");
  s = GoodSample();
  s.clear_gyro();
  expect(s, "gyro");
  s = GoodSample();
  s.mutable_orientation()->set_w(3);
  expect(s, "orientation");
}

TEST(WireConvert, SkeletonRoundTripsThroughTheWire) {
  Result<Take> take = ReadBvhFile(testing::MocapDir() / "xia" / "old_13_000.bvh");
  ASSERT_TRUE(take.ok());
  SkeletonInfo info;
  info.skeleton = take->skeleton;
  info.metres_per_unit = 0.01;
  info.action_labels = {"walking", "other"};
  wire::SkeletonDescription desc;
  DescribeSkeleton(info, &desc);
  Result<SkeletonInfo> back = SkeletonFromWire(desc);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(back->skeleton.SameHierarchy(take->skeleton));
  EXPECT_EQ(back->skeleton.channel_count, take->skeleton.channel_count);
  EXPECT_EQ(back->action_labels, info.action_labels);

  wire::SkeletonDescription bad = desc;
  bad.mutable_joints(3)->set_parent(5);
  EXPECT_FALSE(SkeletonFromWire(bad).ok());
  bad = desc;
  bad.mutable_joints(0)->set_channels("Xposition Wrotation");
  Result<SkeletonInfo> r = SkeletonFromWire(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("Wrotation"), std::string::npos);

  // Humanoid bone names travel with the joints, and only names Unity knows.
  info.humanoid.assign(info.skeleton.joints.size(), "");
  info.humanoid[0] = "Hips";
  info.humanoid[3] = "LeftLowerLeg";
  DescribeSkeleton(info, &desc);
  back = SkeletonFromWire(desc);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->humanoid, info.humanoid);
  bad = desc;
  bad.mutable_joints(2)->set_humanoid("Tail");
  r = SkeletonFromWire(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("'Tail' is not a Unity HumanBodyBones name"), std::string::npos);
  bad = desc;
  bad.mutable_joints(2)->set_humanoid("Hips");
  EXPECT_FALSE(SkeletonFromWire(bad).ok());

  // The T-pose travels with the joints: unit rotations on every joint, or on none.
  info.t_pose.assign(info.skeleton.joints.size(), glm::angleAxis(0.25, glm::dvec3(0, 0, 1)));
  DescribeSkeleton(info, &desc);
  back = SkeletonFromWire(desc);
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->t_pose.size(), info.t_pose.size());
  EXPECT_NEAR(std::abs(glm::dot(back->t_pose[7], info.t_pose[7])), 1.0, 1e-6);
  const auto refused = [&](const wire::SkeletonDescription& d, const std::string& why) {
    Result<SkeletonInfo> r = SkeletonFromWire(d);
    ASSERT_FALSE(r.ok()) << why;
    EXPECT_NE(r.error().message.find(why), std::string::npos) << r.error().message;
  };
  bad = desc;
  bad.mutable_joints(4)->clear_t_pose();
  refused(bad, "joint 4 ('" + desc.joints(4).name() + "'): t_pose has 0 values");
  bad = desc;
  bad.mutable_joints(0)->clear_t_pose();
  refused(bad, "joint 1 ('" + desc.joints(1).name() + "'): t_pose has 4 values");
  bad = desc;
  bad.mutable_joints(4)->add_t_pose(0);
  refused(bad, "t_pose has 5 values");
  bad = desc;
  bad.mutable_joints(0)->set_t_pose(0, 3);
  refused(bad, "t_pose is not a unit rotation");
  bad = desc;
  bad.mutable_joints(2)->set_t_pose(1, std::numeric_limits<float>::quiet_NaN());
  refused(bad, "t_pose is not a unit rotation");
  bad = desc;
  for (wire::SkeletonJoint& j : *bad.mutable_joints()) j.clear_t_pose();
  back = SkeletonFromWire(bad);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(back->t_pose.empty());  // an older server's
}

TEST(WireConvert, PoseRoundTripAndValidation) {
  SkeletonInfo info;
  info.skeleton.joints.resize(3);
  info.action_labels = {"a", "b"};
  std::vector<glm::dquat> rot = {glm::angleAxis(0.5, glm::dvec3(1, 0, 0)), glm::dquat(1, 0, 0, 0),
                                 glm::angleAxis(-1.0, glm::dvec3(0, 0, 1))};
  wire::PoseFrame p;
  PoseToWire({0.1, 0.9, -0.2}, rot, &p);
  p.set_action(1);
  ASSERT_TRUE(ValidatePose(p, info).ok());
  glm::dvec3 root;
  std::vector<glm::dquat> back;
  PoseFromWire(p, &root, &back);
  EXPECT_NEAR(root.y, 0.9, 1e-6);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(glm::dot(back[j], rot[j]), 1.0, 1e-6);
  p.set_action(2);
  EXPECT_FALSE(ValidatePose(p, info).ok());
  p.set_action(0);
  p.mutable_rotations()->RemoveLast();
  EXPECT_FALSE(ValidatePose(p, info).ok());
}

}  // namespace
}  // namespace posewatch
