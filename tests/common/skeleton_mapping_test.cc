#include "common/skeleton/skeleton_mapping.h"

#include <algorithm>

#include <gtest/gtest.h>

#include "common/bvh/bvh_reader.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

TEST(SkeletonMapping, ShippedMappingsFitTheirCollections) {
  Result<std::vector<SkeletonMapping>> mappings = LoadMappings(testing::SkeletonDir());
  ASSERT_TRUE(mappings) << mappings.error().message;
  const std::pair<const char*, const char*> cases[] = {
      {"xia/old_13_000.bvh", "cmu31"},
      {"cmu-cc/005_01.bvh", "cc-base"},
      {"cmu-cc/002_01.bvh", "cc-base"},  // rooted at RL_BoneRoot
      {"bandai/dataset-1/dataset-1_run_normal_001.bvh", "bandai"}};
  for (const auto& [file, name] : cases) {
    Result<Take> take = ReadBvhFile(testing::MocapDir() / file);
    ASSERT_TRUE(take) << take.error().message;
    Result<const SkeletonMapping*> m = FindMapping(*mappings, take->skeleton, file);
    ASSERT_TRUE(m) << m.error().message;
    EXPECT_EQ((*m)->name, name);
    Result<Take> rooted = Reroot(*take, (*m)->root);
    ASSERT_TRUE(rooted) << rooted.error().message;
    Result<JointMap> joints = ResolveMapping(**m, rooted->skeleton);
    ASSERT_TRUE(joints) << joints.error().message;
    EXPECT_GE(joints->evaluation_joints.size(), 17u);
    EXPECT_EQ(joints->angle_joints.size(), 4u);
    // The humanoid bones avatar tools need at least (VMC out).
    for (const char* bone : {"Hips", "Spine", "Head", "LeftUpperArm", "RightLowerArm", "LeftHand",
                             "LeftUpperLeg", "RightLowerLeg", "RightFoot"}) {
      EXPECT_NE(std::find(joints->humanoid.begin(), joints->humanoid.end(), bone),
                joints->humanoid.end())
          << name << " has no " << bone;
    }
  }
}

TEST(SkeletonMapping, UnitsAreMetresPerUnit) {
  Result<std::vector<SkeletonMapping>> mappings = LoadMappings(testing::SkeletonDir());
  ASSERT_TRUE(mappings);
  for (const SkeletonMapping& m : *mappings) {
    if (m.name == "cmu31") {
      EXPECT_NEAR(m.metres_per_unit, 0.0254 / 0.45, 1e-6);
    } else {
      EXPECT_DOUBLE_EQ(m.metres_per_unit, 0.01) << m.name;
    }
  }
}

TEST(SkeletonMapping, UnknownSkeletonListsItsJoints) {
  Result<std::vector<SkeletonMapping>> mappings = LoadMappings(testing::SkeletonDir());
  ASSERT_TRUE(mappings);
  Result<Take> take = ParseBvh(
      "HIERARCHY\nROOT Pelvis\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
      "JOINT Thigh\n{\nOFFSET 0 -1 0\nCHANNELS 1 Xrotation\nEnd Site\n{\nOFFSET 0 -1 0\n}\n}\n}\n"
      "MOTION\nFrames: 0\nFrame Time: 0.01\n",
      "robot.bvh");
  ASSERT_TRUE(take) << take.error().message;
  Result<const SkeletonMapping*> m = FindMapping(*mappings, take->skeleton, "robot.bvh");
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("robot.bvh: no skeleton mapping fits"), std::string::npos);
  EXPECT_NE(m.error().message.find("Pelvis, Thigh"), std::string::npos) << m.error().message;
}

TEST(SkeletonMapping, BadFilesAreClearErrors) {
  const std::string good = R"(name = "t"
unit = "cm"
up = "y"
root = "Hips"
[sites]
left_wrist = "a"
right_wrist = "a"
left_ankle = "a"
right_ankle = "a"
chest = "a"
left_clavicle = "a"
right_clavicle = "a"
left_hip = "a"
right_hip = "a"
left_forearm = "a"
right_forearm = "a"
waist = "a"
[heading]
left_hip = "a"
right_hip = "a"
[contact]
left_foot = "a"
left_toe = "a"
right_foot = "a"
right_toe = "a"
[evaluation]
joints = ["a"]
angle_joints = ["a"]
)";
  ASSERT_TRUE(ParseMapping(good, "t.toml")) << ParseMapping(good, "t.toml").error().message;
  const auto error_of = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    text.replace(text.find(from), from.size(), to);
    Result<SkeletonMapping> m = ParseMapping(text, "t.toml");
    return m ? std::string("parsed") : m.error().message;
  };
  EXPECT_EQ(error_of("chest = \"a\"\n", ""), "t.toml: missing 'sites.chest'");
  EXPECT_EQ(error_of("unit = \"cm\"", "unit = \"furlong\""),
            "t.toml: unit 'furlong' is not one of m, cm, mm, inch or a number");
  EXPECT_EQ(error_of("up = \"y\"", "up = \"x\""), "t.toml: up must be \"y\" or \"z\", not \"x\"");
  EXPECT_EQ(error_of("root = \"Hips\"", "root = 3"), "t.toml: 'root' must be a string");
  EXPECT_NE(error_of("[heading]", "[heading"), "parsed");
  EXPECT_EQ(error_of("[heading]", "[heading").rfind("t.toml:", 0), 0u);
  const std::string humanoid = "[humanoid]\nHips = \"a\"\n";
  EXPECT_EQ(error_of("[evaluation]", humanoid + "[evaluation]"), "parsed");
  EXPECT_EQ(error_of("[evaluation]", humanoid + "Tail = \"a\"\n[evaluation]"),
            "t.toml:28: 'humanoid.Tail' is not a Unity HumanBodyBones name");
  EXPECT_EQ(error_of("[evaluation]", humanoid + "Head = 2\n[evaluation]"),
            "t.toml:28: 'humanoid.Head' must be a string");
}

}  // namespace
}  // namespace posewatch
