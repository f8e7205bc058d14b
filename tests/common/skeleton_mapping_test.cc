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
  // Placements: where on which segment a remote is strapped.
  const auto placed = [&](const std::string& table) {
    return error_of("chest = \"a\"", "chest = " + table);
  };
  EXPECT_EQ(placed(R"({ segment = "a", toward = "b", along = 0.8, offset = [0, 1, 2.5] })"),
            "parsed");
  EXPECT_EQ(placed("3"), "t.toml:10: 'sites.chest' must be a joint's name or a table");
  EXPECT_EQ(placed(R"({ toward = "b", along = 0.5 })"),
            "t.toml:10: 'sites.chest' needs 'segment', a joint's name");
  EXPECT_EQ(placed(R"({ segment = "a", along = 0.5 })"),
            "t.toml:10: 'sites.chest': 'toward' and 'along' go together");
  EXPECT_EQ(placed(R"({ segment = "a", toward = "b", along = 1.5 })"),
            "t.toml:10: 'sites.chest': 'along' must be a number from 0 to 1 (the fraction of "
            "the way)");
  EXPECT_EQ(placed(R"({ segment = "a", offset = [1, 2] })"),
            "t.toml:10: 'sites.chest': 'offset' must be [x, y, z] in the file's unit");
  EXPECT_EQ(placed(R"({ segment = "a", offset = [1, "x", 2] })"),
            "t.toml:10: 'sites.chest': 'offset' must hold 3 finite numbers");
  EXPECT_EQ(placed(R"({ segment = "a", offset = [1, nan, 2] })"),
            "t.toml:10: 'sites.chest': 'offset' must hold 3 finite numbers");
  EXPECT_EQ(placed(R"({ segment = "a", toward = "a", along = 0.5 })"),
            "t.toml:10: 'sites.chest': 'toward' is the segment itself");
  EXPECT_EQ(placed(R"({ segment = "", offset = [0, 0, 1] })"),
            "t.toml:10: 'sites.chest' needs 'segment', a joint's name");
  EXPECT_EQ(placed(R"("")"), "t.toml:10: 'sites.chest' names no joint");
  EXPECT_EQ(placed(R"({ segment = "a", along_bone = 0.5 })"),
            "t.toml:10: 'sites.chest': unknown key 'along_bone' (known: segment, toward, along, "
            "offset)");
}

// A chain Hips -> Leg -> Foot -> Toe, bones 10 units down then 4 forward.
Result<Take> Leg() {
  return ParseBvh(
      "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition "
      "Zrotation Xrotation Yrotation\nJOINT Leg\n{\nOFFSET 2 -10 0\nCHANNELS 3 Zrotation "
      "Xrotation Yrotation\nJOINT Foot\n{\nOFFSET 0 -10 0\nCHANNELS 3 Zrotation Xrotation "
      "Yrotation\nJOINT Toe\n{\nOFFSET 0 0 4\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd "
      "Site\n{\nOFFSET 0 0 1\n}\n}\n}\n}\n}\nMOTION\nFrames: 0\nFrame Time: 0.01\n",
      "leg.bvh");
}

SkeletonMapping LegMapping() {
  SkeletonMapping m;
  m.file = "leg.toml";
  m.root = m.left_hip = m.right_hip = "Hips";
  m.left_foot = m.right_foot = "Foot";
  m.left_toe = m.right_toe = "Toe";
  m.evaluation_joints = {"Hips", "Foot"};
  for (SitePlacement& p : m.sites) p.segment = "Hips";
  return m;
}

TEST(SkeletonMapping, PlacementIsAnOffsetInTheSegmentsFrame) {
  Result<Take> leg = Leg();
  ASSERT_TRUE(leg) << leg.error().message;
  SkeletonMapping m = LegMapping();
  const int ankle = static_cast<int>(SensorSite::kLeftAnkle);
  const int chest = static_cast<int>(SensorSite::kChest);
  m.sites[ankle] = {"Leg", "Toe", 0.75, glm::dvec3(1, 0, 0)};  // Leg -> Toe at rest: (0, -10, 4)
  m.sites[chest] = {"Hips", "", 0.0, glm::dvec3(0, 3, 5)};
  Result<JointMap> joints = ResolveMapping(m, leg->skeleton);
  ASSERT_TRUE(joints) << joints.error().message;
  EXPECT_EQ(joints->sites[ankle], leg->skeleton.Find("Leg"));
  EXPECT_EQ(joints->site_offsets[ankle], glm::dvec3(1, -7.5, 3));
  EXPECT_EQ(joints->site_offsets[chest], glm::dvec3(0, 3, 5));
  EXPECT_EQ(joints->site_offsets[static_cast<int>(SensorSite::kWaist)], glm::dvec3(0.0));

  m.sites[ankle] = {"Foot", "Leg", 0.5, glm::dvec3(0.0), 7};  // up the chain
  joints = ResolveMapping(m, leg->skeleton);
  ASSERT_FALSE(joints);
  EXPECT_EQ(joints.error().message,
            "leg.toml:7: sites.left_ankle: 'Leg' is not below segment 'Foot'");
  m.sites[ankle] = {"Leg", "Knee", 0.5, glm::dvec3(0.0)};
  joints = ResolveMapping(m, leg->skeleton);
  ASSERT_FALSE(joints);
  EXPECT_EQ(joints.error().message, "leg.toml: joints not in the skeleton: Knee");
}

}  // namespace
}  // namespace posewatch
