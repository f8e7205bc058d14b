#include "common/skeleton/t_pose.h"

#include <algorithm>

#include <gtest/gtest.h>
#include <glm/gtc/constants.hpp>

#include "common/skeleton/forward_kinematics.h"

namespace posewatch {
namespace {

constexpr glm::dvec3 kUp(0, 1, 0);

// A small rig laid out as cc-base and bandai are at rest: every bone along
// +y, the legs too.
struct Rig {
  Skeleton skeleton;
  std::vector<std::string> humanoid;
  int Add(const std::string& name, int parent, glm::dvec3 offset, const char* bone) {
    Joint j;
    j.name = name;
    j.parent = parent;
    j.offset = offset;
    skeleton.joints.push_back(j);
    humanoid.push_back(bone);
    return static_cast<int>(skeleton.joints.size()) - 1;
  }
};

Rig LineRig() {
  Rig r;
  const int hips = r.Add("hips", -1, {0, 0, 0}, "Hips");
  const int chest = r.Add("chest", hips, {0, 20, 0}, "Chest");
  r.Add("head", chest, {0, 30, 0}, "Head");
  for (int side : {1, -1}) {
    const bool left = side > 0;
    const std::string s = left ? "left " : "right ";
    const int arm =
        r.Add(s + "arm", chest, {side * 15.0, 25, 0}, left ? "LeftUpperArm" : "RightUpperArm");
    const int fore = r.Add(s + "fore", arm, {0, 28, 0}, left ? "LeftLowerArm" : "RightLowerArm");
    r.Add(s + "hand", fore, {0, 25, 0}, left ? "LeftHand" : "RightHand");
    const int thigh =
        r.Add(s + "thigh", hips, {side * 10.0, -5, 0}, left ? "LeftUpperLeg" : "RightUpperLeg");
    const int shin = r.Add(s + "shin", thigh, {0, 45, 0}, left ? "LeftLowerLeg" : "RightLowerLeg");
    r.Add(s + "foot", shin, {0, 45, 0}, left ? "LeftFoot" : "RightFoot");
  }
  return r;
}

// Its neutral pose, nothing where a T-pose has it: the trunk leaning 20
// degrees forward; both legs turned down and 29 degrees forward about x,
// the right one first a quarter turn about its own bone (another twist);
// the arms hanging.
std::vector<glm::dquat> Neutral(const Rig& r) {
  std::vector<glm::dquat> q(r.skeleton.joints.size(), glm::dquat(1, 0, 0, 0));
  const double pi = glm::pi<double>();
  const glm::dquat leg = glm::angleAxis(pi - 0.5, glm::dvec3(1, 0, 0));
  q[0] = glm::angleAxis(0.35, glm::dvec3(1, 0, 0));
  for (size_t j = 0; j < q.size(); ++j) {
    if (r.humanoid[j] == "LeftUpperLeg") q[j] = leg;
    if (r.humanoid[j] == "RightUpperLeg") q[j] = leg * glm::angleAxis(pi / 2, glm::dvec3(0, 1, 0));
    if (r.humanoid[j] == "LeftUpperArm") q[j] = glm::angleAxis(0.95 * pi, glm::dvec3(0, 0, 1));
    if (r.humanoid[j] == "RightUpperArm") q[j] = glm::angleAxis(-0.95 * pi, glm::dvec3(0, 0, 1));
  }
  return q;
}

TEST(TPose, EveryBonePointsWhereATPoseHasItAndKeepsItsTwist) {
  const Rig rig = LineRig();
  Result<std::vector<glm::dquat>> t = MakeTPose(rig.skeleton, rig.humanoid, Neutral(rig), kUp);
  ASSERT_TRUE(t.ok()) << t.error().message;
  const size_t n = rig.skeleton.joints.size();
  std::vector<glm::dvec3> offsets(n), positions(n);
  std::vector<glm::dquat> globals(n);
  for (size_t j = 0; j < n; ++j) offsets[j] = rig.skeleton.joints[j].offset;
  ASSERT_TRUE((ForwardKinematicsJob{&rig.skeleton, *t, offsets, positions, globals}.Run()));
  const auto direction = [&](const char* from, const char* to) {
    const auto find = [&](const char* bone) {
      return std::find(rig.humanoid.begin(), rig.humanoid.end(), bone) - rig.humanoid.begin();
    };
    return glm::normalize(positions[find(to)] - positions[find(from)]);
  };
  const auto near = [](glm::dvec3 a, glm::dvec3 b) { return glm::length(a - b) < 1e-9; };
  EXPECT_TRUE(near(direction("Hips", "Chest"), {0, 1, 0}));
  EXPECT_TRUE(near(direction("Chest", "Head"), {0, 1, 0}));
  EXPECT_TRUE(near(direction("LeftUpperArm", "LeftLowerArm"), {1, 0, 0}));
  EXPECT_TRUE(near(direction("LeftLowerArm", "LeftHand"), {1, 0, 0}));
  EXPECT_TRUE(near(direction("RightUpperArm", "RightLowerArm"), {-1, 0, 0}));
  EXPECT_TRUE(near(direction("LeftUpperLeg", "LeftLowerLeg"), {0, -1, 0}));
  EXPECT_TRUE(near(direction("RightLowerLeg", "RightFoot"), {0, -1, 0}));
  // Each bone keeps the neutral pose's twist, turned only in the plane of its
  // swing: the left leg's own z points back, the right leg's (a quarter turn
  // more) to the left, and the arm's stays to the front.
  const auto global = [&](const char* bone) {
    return globals[std::find(rig.humanoid.begin(), rig.humanoid.end(), bone) -
                   rig.humanoid.begin()];
  };
  EXPECT_TRUE(near(global("LeftUpperLeg") * glm::dvec3(0, 0, 1), {0, 0, -1}));
  EXPECT_TRUE(near(global("RightUpperLeg") * glm::dvec3(0, 0, 1), {1, 0, 0}));
  EXPECT_TRUE(near(global("LeftUpperArm") * glm::dvec3(0, 0, 1), {0, 0, 1}));
}

// A leg pointing straight up (the line rig at rest) turns down by half a
// turn in the plane of the body, so that its front stays in front.
TEST(TPose, ABoneOppositeItsTPoseTurnsInThePlaneOfTheBody) {
  const Rig rig = LineRig();
  const size_t n = rig.skeleton.joints.size();
  Result<std::vector<glm::dquat>> t = MakeTPose(
      rig.skeleton, rig.humanoid, std::vector<glm::dquat>(n, glm::dquat(1, 0, 0, 0)), kUp);
  ASSERT_TRUE(t.ok()) << t.error().message;
  std::vector<glm::dvec3> offsets(n), positions(n);
  std::vector<glm::dquat> globals(n);
  for (size_t j = 0; j < n; ++j) offsets[j] = rig.skeleton.joints[j].offset;
  ASSERT_TRUE((ForwardKinematicsJob{&rig.skeleton, *t, offsets, positions, globals}.Run()));
  const size_t thigh =
      std::find(rig.humanoid.begin(), rig.humanoid.end(), "LeftUpperLeg") - rig.humanoid.begin();
  EXPECT_LT(glm::length(globals[thigh] * glm::dvec3(0, 1, 0) - glm::dvec3(0, -1, 0)), 1e-9);
  EXPECT_LT(glm::length(globals[thigh] * glm::dvec3(0, 0, 1) - glm::dvec3(0, 0, 1)), 1e-9);
}

TEST(TPose, ARigWithoutHipsOrNotYUpOrWithAnotherJointCountIsAnError) {
  Rig rig = LineRig();
  EXPECT_FALSE(MakeTPose(rig.skeleton, rig.humanoid, {}, kUp).ok());
  Result<std::vector<glm::dquat>> t =
      MakeTPose(rig.skeleton, rig.humanoid, Neutral(rig), glm::dvec3(0, 0, 1));
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.error().message.find("up axis is not y"), std::string::npos) << t.error().message;
  rig.humanoid[0].clear();
  t = MakeTPose(rig.skeleton, rig.humanoid, Neutral(rig), kUp);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.error().message.find("Hips"), std::string::npos) << t.error().message;
}

TEST(PoseAverage, TheMeanOfRotationsOnBothHemispheresIsTheirMean) {
  PoseAverage mean;
  const glm::dquat a = glm::angleAxis(0.2, glm::dvec3(0, 1, 0));
  const glm::dquat b = glm::angleAxis(0.4, glm::dvec3(0, 1, 0));
  mean.Add(std::vector<glm::dquat>{a});
  mean.Add(std::vector<glm::dquat>{-b});    // the same rotation as b
  mean.Add(std::vector<glm::dquat>{a, b});  // another joint count: not a pose of this rig
  ASSERT_EQ(mean.count(), 2u);
  const std::vector<glm::dquat> m = mean.Mean();
  ASSERT_EQ(m.size(), 1u);
  EXPECT_NEAR(std::abs(glm::dot(m[0], glm::angleAxis(0.3, glm::dvec3(0, 1, 0)))), 1.0, 1e-12);
  EXPECT_TRUE(PoseAverage().Mean().empty());
}

}  // namespace
}  // namespace posewatch
