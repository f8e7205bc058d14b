#include "common/bvh/bvh_reader.h"

#include <gtest/gtest.h>

#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

// Two joints and an End Site; position channels on the child (as bandai has),
// tabs, CRLF line ends, an exponent and a leading '+'.
const char* kSmall =
    "HIERARCHY\r\n"
    "ROOT Hips\r\n"
    "{\r\n"
    "\tOFFSET 0 0 0\r\n"
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n"
    "\tJOINT Spine\r\n"
    "\t{\r\n"
    "\t\tOFFSET 0 10 0\r\n"
    "\t\tCHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation\r\n"
    "\t\tEnd Site\r\n"
    "\t\t{\r\n"
    "\t\t\tOFFSET 0 5 0\r\n"
    "\t\t}\r\n"
    "\t}\r\n"
    "}\r\n"
    "MOTION\r\n"
    "Frames: 2\r\n"
    "Frame Time: 0.0333333\r\n"
    "1 2 3 90 0 0 0 10 0 0 0 0\r\n"
    "1.5e0 +2 3 0 0 0 0 10 0 45 0 0\r\n";

TEST(BvhReader, ParsesHierarchyChannelsAndFrames) {
  Result<Take> take = ParseBvh(kSmall, "small.bvh");
  ASSERT_TRUE(take) << take.error().message;
  const Skeleton& s = take->skeleton;
  ASSERT_EQ(s.joints.size(), 3u);
  EXPECT_EQ(s.joints[0].name, "Hips");
  EXPECT_EQ(s.joints[1].name, "Spine");
  EXPECT_EQ(s.joints[1].parent, 0);
  EXPECT_TRUE(s.joints[2].is_end_site);
  EXPECT_EQ(s.joints[2].name, "Spine_End");
  EXPECT_EQ(s.joints[2].parent, 1);
  EXPECT_EQ(s.joints[1].offset, glm::dvec3(0, 10, 0));
  EXPECT_EQ(s.channel_count, 12);
  EXPECT_EQ(s.joints[1].first_channel, 6);
  EXPECT_EQ(s.joints[1].channels[3], Channel::kYrotation);
  EXPECT_EQ(take->frame_count, 2);
  EXPECT_DOUBLE_EQ(take->frame_time, 0.0333333);
  EXPECT_DOUBLE_EQ(take->Frame(1)[0], 1.5);
  EXPECT_DOUBLE_EQ(take->Frame(1)[1], 2.0);
  EXPECT_DOUBLE_EQ(take->Frame(1)[9], 45.0);
}

TEST(BvhReader, AcceptsSpacesAndTrailingBlankLines) {
  std::string text = kSmall;
  for (char& c : text) {
    if (c == '\t') c = ' ';
  }
  text += "\r\n\n";
  Result<Take> take = ParseBvh(text, "spaces.bvh");
  ASSERT_TRUE(take) << take.error().message;
  EXPECT_EQ(take->frame_count, 2);
}

TEST(BvhReader, ReadsEveryCollection) {
  for (const char* file : {"xia/old_13_000.bvh", "cmu-cc/002_01.bvh", "cmu-cc/005_01.bvh",
                           "bandai/dataset-1/dataset-1_walk_old_001.bvh"}) {
    Result<Take> take = ReadBvhFile(testing::MocapDir() / file);
    ASSERT_TRUE(take) << take.error().message;
    EXPECT_GT(take->frame_count, 10) << file;
    EXPECT_EQ(take->values.size(),
              static_cast<size_t>(take->frame_count) * take->skeleton.channel_count);
  }
}

struct BadCase {
  const char* name;
  std::string text;
  const char* expected;  // in the message, after "bad.bvh:"
};

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

class BvhReaderErrors : public ::testing::TestWithParam<BadCase> {};

TEST_P(BvhReaderErrors, NamesFileAndLine) {
  Result<Take> take = ParseBvh(GetParam().text, "bad.bvh");
  ASSERT_FALSE(take) << "parsed without error";
  EXPECT_NE(take.error().message.find(GetParam().expected), std::string::npos)
      << "message: " << take.error().message;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BvhReaderErrors,
    ::testing::Values(
        BadCase{"empty", "", "bad.bvh:1: file is empty"},
        BadCase{"blank", "  \n\n", "bad.bvh:1: file is empty"},
        BadCase{"missing_motion", std::string(kSmall).substr(0, std::string(kSmall).find("MOTION")),
                "missing MOTION section"},
        BadCase{"fewer_frames", Replace(kSmall, "Frames: 2", "Frames: 3"),
                "file ends after 2 frame lines, 'Frames:' says 3"},
        BadCase{"more_frames", Replace(kSmall, "Frames: 2", "Frames: 1"),
                "bad.bvh:20: more frame lines than 'Frames: 1'"},
        BadCase{"wrong_value_count", Replace(kSmall, "1 2 3 90 0 0 0 10 0 0 0 0", "1 2 3 90 0 0 0"),
                "bad.bvh:19: frame 0 has 7 values, the hierarchy declares 12 channels"},
        BadCase{"not_a_number", Replace(kSmall, "1 2 3 90", "1 2 x3 90"),
                "bad.bvh:19: value 3: 'x3' is not a number"},
        BadCase{"not_finite", Replace(kSmall, "1 2 3 90", "1 2 nan 90"),
                "bad.bvh:19: value 3: 'nan' is not a number"},
        BadCase{"bad_offset", Replace(kSmall, "OFFSET 0 10 0", "OFFSET 0 ten 0"),
                "bad.bvh:8: OFFSET of 'Spine': 'ten' is not a number"},
        BadCase{"unknown_channel",
                Replace(kSmall, "Yrotation Xrotation Zrotation", "Yrotation Wrotation Zrotation"),
                "bad.bvh:9: unknown channel 'Wrotation'"},
        BadCase{"unclosed_brace", Replace(kSmall, "\t}\r\n}\r\nMOTION", "\t}\r\nMOTION"),
                "unbalanced braces: MOTION inside joint 'Hips'"},
        BadCase{"extra_brace", Replace(kSmall, "}\r\nMOTION", "}\r\n}\r\nMOTION"),
                "bad.bvh:16: unbalanced braces: unexpected '}'"},
        BadCase{
            "truncated_hierarchy", std::string(kSmall).substr(0, std::string(kSmall).find("\t\t}")),
            "bad.bvh:13: unbalanced braces: joint 'Spine_End' opened at line 10 is never closed"},
        BadCase{"joint_without_offset", Replace(kSmall, "\t\tOFFSET 0 10 0\r\n", ""),
                "joint 'Spine' has no OFFSET"},
        BadCase{"bad_frame_time", Replace(kSmall, "Frame Time: 0.0333333", "Frame Time: 0"),
                "Frame Time: must be positive"},
        BadCase{"no_hierarchy", "MOTION\nFrames: 0\n", "bad.bvh:1: expected HIERARCHY"},
        // Found by fuzz_bvh_reader: a count beyond int (undefined), and one
        // that would set aside gigabytes for a file of a few lines.
        BadCase{"frames_beyond_int", Replace(kSmall, "Frames: 2", "Frames: 1e300"),
                "Frames: must be a whole number from 0 to 100000000"},
        BadCase{"frames_beyond_the_file", Replace(kSmall, "Frames: 2", "Frames: 90000000"),
                "Frames: 90000000 is more than the rest of the file holds"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(BvhReader, MissingFileIsAnError) {
  Result<Take> take = ReadBvhFile("/nonexistent/take.bvh");
  ASSERT_FALSE(take);
  EXPECT_NE(take.error().message.find("/nonexistent/take.bvh"), std::string::npos);
}

}  // namespace
}  // namespace posewatch
