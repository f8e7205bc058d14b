#include "common/bvh/bvh_stream.h"

#include <gtest/gtest.h>

#include "common/bvh/bvh_reader.h"
#include "common/bvh/bvh_writer.h"
#include "common/util/file_io.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

// A take written frame by frame reads back as the same take, and its file
// appears under its name only once it is finished.
TEST(BvhStream, ATakeWrittenFrameByFrameReadsBackTheSame) {
  Result<Take> take = ReadBvhFile(testing::MocapDir() / "xia" / "old_13_000.bvh");
  ASSERT_TRUE(take.ok()) << take.error().message;
  ASSERT_GT(take->frame_count * take->skeleton.channel_count * 8, 64 << 10);  // several blocks
  testing::ScratchDir dir;
  const std::filesystem::path path = dir.path() / "poses.bvh";
  BvhStream stream;
  ASSERT_TRUE(stream.Open(path, take->skeleton, take->frame_time).ok());
  for (int f = 0; f < take->frame_count; ++f) ASSERT_TRUE(stream.Append(take->Frame(f)).ok());
  EXPECT_EQ(stream.frames(), take->frame_count);
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "poses.bvh.part"));
  ASSERT_TRUE(stream.Finish().ok());
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "poses.bvh.part"));
  // Byte for byte what the whole-take writer writes, but for the count's zeros.
  Result<std::string> text = ReadFile(path);
  ASSERT_TRUE(text.ok());
  std::string expected = FormatBvh(*take);
  const std::string count = "Frames: " + std::to_string(take->frame_count);
  expected.replace(expected.find(count), count.size(),
                   "Frames: " + std::string(10 - std::to_string(take->frame_count).size(), '0') +
                       std::to_string(take->frame_count));
  EXPECT_EQ(*text, expected);
  Result<Take> back = ReadBvhFile(path);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->frame_count, take->frame_count);
  EXPECT_EQ(back->values, take->values);
}

// A stream given up (a crash of the take, a full disk) leaves no file, and
// one that cannot be created says where.
TEST(BvhStream, AnUnfinishedFileIsRemovedAndAnUncreatableOneNamed) {
  Result<Take> take = ReadBvhFile(testing::MocapDir() / "xia" / "old_13_000.bvh");
  ASSERT_TRUE(take.ok()) << take.error().message;
  testing::ScratchDir dir;
  {
    BvhStream stream;
    ASSERT_TRUE(stream.Open(dir.path() / "poses.bvh", take->skeleton, take->frame_time).ok());
    ASSERT_TRUE(stream.Append(take->Frame(0)).ok());
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
  // A leftover of a crashed server is taken over.
  ASSERT_TRUE(WriteFileAtomically(dir.path() / "poses.bvh.part", "half a take").ok());
  BvhStream again;
  ASSERT_TRUE(again.Open(dir.path() / "poses.bvh", take->skeleton, take->frame_time).ok());
  ASSERT_TRUE(again.Finish().ok());
  Result<Take> empty = ReadBvhFile(dir.path() / "poses.bvh");
  ASSERT_TRUE(empty.ok()) << empty.error().message;
  EXPECT_EQ(empty->frame_count, 0);

  BvhStream nowhere;
  const Status s = nowhere.Open(dir.path() / "gone" / "poses.bvh", take->skeleton, 0.1);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("gone/poses.bvh.part: cannot create"), std::string::npos)
      << s.error().message;
  EXPECT_FALSE(nowhere.Append(take->Frame(0)).ok());
  EXPECT_FALSE(nowhere.Finish().ok());
}

}  // namespace
}  // namespace posewatch
