#include "common/bvh/bvh_writer.h"

#include <cmath>

#include <gtest/gtest.h>

#include "common/bvh/bvh_reader.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

void ExpectSameMotion(const Take& a, const Take& b, const std::string& what) {
  ASSERT_TRUE(a.skeleton.SameHierarchy(b.skeleton)) << what;
  for (size_t j = 0; j < a.skeleton.joints.size(); ++j) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_NEAR(a.skeleton.joints[j].offset[k], b.skeleton.joints[j].offset[k], 1e-6) << what;
    }
  }
  ASSERT_EQ(a.frame_count, b.frame_count) << what;
  ASSERT_NEAR(a.frame_time, b.frame_time, 1e-9) << what;
  ASSERT_EQ(a.values.size(), b.values.size()) << what;
  for (size_t i = 0; i < a.values.size(); ++i) {
    ASSERT_NEAR(a.values[i], b.values[i], 1e-6) << what << " value " << i;
  }
}

// read -> write -> read gives the same motion, on every take of every collection.
TEST(BvhWriter, RoundTripsEveryCollection) {
  int files = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(testing::MocapDir())) {
    if (entry.path().extension() != ".bvh") continue;
    // Every file of the small collections, every 20th of the large one.
    if (entry.path().string().find("bandai") != std::string::npos && files++ % 20 != 0) continue;
    Result<Take> first = ReadBvhFile(entry.path());
    ASSERT_TRUE(first) << first.error().message;
    Result<Take> second = ParseBvh(FormatBvh(*first), "rewritten");
    ASSERT_TRUE(second) << entry.path() << ": " << second.error().message;
    ExpectSameMotion(*first, *second, entry.path().string());
  }
}

TEST(BvhWriter, WritesFileAtomically) {
  testing::ScratchDir dir;
  Result<Take> take = ReadBvhFile(testing::MocapDir() / "xia/old_13_000.bvh");
  ASSERT_TRUE(take);
  const auto path = dir.path() / "out.bvh";
  ASSERT_TRUE(WriteBvhFile(path, *take));
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".tmp"));
  Result<Take> back = ReadBvhFile(path);
  ASSERT_TRUE(back) << back.error().message;
  ExpectSameMotion(*take, *back, "file");
}

TEST(BvhWriter, UnwritableFolderIsAnError) {
  Take take;
  Status s = WriteBvhFile("/nonexistent-folder/out.bvh", take);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("/nonexistent-folder/out.bvh"), std::string::npos);
}

}  // namespace
}  // namespace posewatch
