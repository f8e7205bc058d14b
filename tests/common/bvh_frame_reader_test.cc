#include "common/bvh/bvh_frame_reader.h"

#include <gtest/gtest.h>

#include "common/bvh/bvh_reader.h"
#include "common/bvh/bvh_writer.h"
#include "common/util/file_io.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

class BvhFrameReaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Result<Take> take = ReadBvhFile(testing::MocapDir() / "xia" / "old_13_000.bvh");
    ASSERT_TRUE(take.ok()) << take.error().message;
    take_ = std::move(*take);
  }
  // TEXT as a file of the scratch folder.
  std::filesystem::path Write(const std::string& text) {
    const std::filesystem::path path = dir_.path() / "poses.bvh";
    EXPECT_TRUE(WriteFileAtomically(path, text).ok());
    return path;
  }
  // The take's file, with its frame line F (0-based) replaced by LINE.
  std::string WithFrameLine(int f, const std::string& line) const {
    std::string text = FormatBvh(take_);
    size_t at = text.find("Frame Time:");
    for (int i = 0; i <= f; ++i) at = text.find('\n', at) + 1;
    text.replace(at, text.find('\n', at) - at, line);
    return text;
  }
  // The line number of frame line F in the take's file.
  int LineOf(int f) const {
    const std::string text = FormatBvh(take_);
    const size_t frame_time = text.find("Frame Time:");
    return static_cast<int>(std::count(text.begin(), text.begin() + frame_time, '\n')) + 2 + f;
  }

  Take take_;
  testing::ScratchDir dir_;
};

// Every frame, read in order and out of it, is the one the whole-file reader
// reads: the blocks read ahead serve the next frames and are read again on a seek.
TEST_F(BvhFrameReaderTest, EachFrameIsTheWholeFilesFrame) {
  ASSERT_GT(take_.frame_count * take_.skeleton.channel_count * 8, 64 << 10);  // several blocks
  // Blank lines, and a last line without its '\n', are no frames.
  std::string text = FormatBvh(take_);
  text.insert(text.find('\n', text.find("Frame Time:")) + 1, "\n  \t\n");
  ASSERT_EQ(text.back(), '\n');
  text.pop_back();
  Result<BvhFrameReader> r = BvhFrameReader::Open(Write(text));
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->frame_count(), take_.frame_count);
  EXPECT_EQ(r->frame_time(), take_.frame_time);
  EXPECT_TRUE(r->skeleton().SameHierarchy(take_.skeleton));
  std::vector<double> values(static_cast<size_t>(take_.skeleton.channel_count));
  const auto expect_frame = [&](int f) {
    ASSERT_TRUE(r->Read(f, values).ok()) << f;
    const std::span<const double> want = take_.Frame(f);
    ASSERT_TRUE(std::equal(values.begin(), values.end(), want.begin())) << "frame " << f;
  };
  for (int f = 0; f < take_.frame_count; ++f) expect_frame(f);
  for (int f : {take_.frame_count - 1, 0, take_.frame_count / 2, 3}) expect_frame(f);
  EXPECT_FALSE(r->Read(take_.frame_count, values).ok());
  EXPECT_FALSE(r->Read(-1, values).ok());
}

// A header longer than the first read is read again, longer; one past a
// MiB is refused.
TEST_F(BvhFrameReaderTest, AHeaderLongerThanTheFirstReadIsReadWhole) {
  std::string text = FormatBvh(take_);
  text.insert(text.find("HIERARCHY") + 9, std::string(200'000, ' '));
  Result<BvhFrameReader> r = BvhFrameReader::Open(Write(text));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->frame_count(), take_.frame_count);
  std::vector<double> values(static_cast<size_t>(take_.skeleton.channel_count));
  ASSERT_TRUE(r->Read(take_.frame_count - 1, values).ok());
  EXPECT_EQ(values[0], take_.Frame(take_.frame_count - 1)[0]);
  text.insert(text.find("HIERARCHY") + 9, std::string(1 << 20, ' '));
  r = BvhFrameReader::Open(Write(text));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("a header is read from the first 1 MiB"), std::string::npos)
      << r.error().message;
}

// A file that is not what its header says is refused when it is opened,
// naming the file and the line.
TEST_F(BvhFrameReaderTest, AFileOtherThanItsHeaderSaysIsRefusedNamingTheLine) {
  const auto refused = [&](const std::string& text, const std::string& what) {
    Result<BvhFrameReader> r = BvhFrameReader::Open(Write(text));
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_NE(r.error().message.find((dir_.path() / "poses.bvh").string() + ":"), std::string::npos)
        << r.error().message;
    EXPECT_NE(r.error().message.find(what), std::string::npos) << r.error().message;
  };
  std::string text = FormatBvh(take_);
  const std::string last = text.substr(text.rfind('\n', text.size() - 2) + 1);
  refused(text.substr(0, text.size() - last.size()),
          "file ends after " + std::to_string(take_.frame_count - 1) + " frame lines");
  refused(text + last, "more frame lines than 'Frames: " + std::to_string(take_.frame_count));
  refused(text + last, ":" + std::to_string(LineOf(take_.frame_count)) + ": more frame lines");
  refused("", "file is empty");
  refused(text.substr(0, text.find("MOTION")), "missing MOTION section");
  std::string huge = text;
  const std::string count = "Frames: " + std::to_string(take_.frame_count);
  huge.replace(huge.find(count), count.size(), "Frames: 90000000");
  refused(huge, "more than the rest of the file holds");
}

// Line numbers past the first block's blank lines, and a damaged header
// in a file longer than the first read: what is wrong is named, and where.
TEST_F(BvhFrameReaderTest, LinesPastTheFirstBlockAreNamedRight) {
  const int late = take_.frame_count - 3;
  std::string text = WithFrameLine(late, "1 2 3 x");
  size_t at = text.find("Frame Time:");
  for (int i = 0; i <= late - 20; ++i) at = text.find('\n', at) + 1;  // frame late-20's line
  ASSERT_GT(at, 64u << 10) << "in the first block";
  text.insert(at, "\n \n\t\n");
  Result<BvhFrameReader> r = BvhFrameReader::Open(Write(text));
  ASSERT_TRUE(r.ok()) << r.error().message;
  std::vector<double> values(static_cast<size_t>(take_.skeleton.channel_count));
  Status bad = r->Read(late, values);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("poses.bvh:" + std::to_string(LineOf(late) + 3) + ": value 4"),
            std::string::npos)
      << bad.error().message;
  Take longer = take_;  // past the most a header is read from
  for (int copy = 0; copy < 8; ++copy)
    longer.values.insert(longer.values.end(), take_.values.begin(), take_.values.end());
  longer.frame_count *= 9;
  text = FormatBvh(longer);
  ASSERT_GT(text.size(), 1u << 20);
  text.replace(text.find("ROOT"), 4, "RooT");
  r = BvhFrameReader::Open(Write(text));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("poses.bvh:2: expected ROOT"), std::string::npos)
      << r.error().message;
}

// A damaged frame is found when it is read: the error names its line and
// value, and the frames around it still read.
TEST_F(BvhFrameReaderTest, ADamagedFrameIsAnErrorNamingItsLineAndValue) {
  Result<BvhFrameReader> r = BvhFrameReader::Open(Write(WithFrameLine(7, "1 2 x 4")));
  ASSERT_TRUE(r.ok()) << r.error().message;
  std::vector<double> values(static_cast<size_t>(take_.skeleton.channel_count));
  EXPECT_TRUE(r->Read(6, values).ok());
  Status bad = r->Read(7, values);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("poses.bvh:" + std::to_string(LineOf(7)) +
                                     ": value 3: 'x' is not a number"),
            std::string::npos)
      << bad.error().message;
  EXPECT_TRUE(r->Read(8, values).ok());
  // Blank lines before it count in its line's number.
  std::string text = WithFrameLine(7, "1 2 x 4");
  text.insert(text.find('\n', text.find("Frame Time:")) + 1, "\n\n");
  size_t at = text.find("Frame Time:");
  for (int i = 0; i < 5; ++i) at = text.find('\n', at) + 1;  // past the blanks, frames 0 and 1
  text.insert(at, " \n");
  r = BvhFrameReader::Open(Write(text));
  ASSERT_TRUE(r.ok()) << r.error().message;
  bad = r->Read(7, values);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("poses.bvh:" + std::to_string(LineOf(7) + 3) + ": value 3"),
            std::string::npos)
      << bad.error().message;
  r = BvhFrameReader::Open(Write(WithFrameLine(2, "1 2 3")));
  ASSERT_TRUE(r.ok());
  bad = r->Read(2, values);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("frame 2 has 3 values, the hierarchy declares " +
                                     std::to_string(take_.skeleton.channel_count)),
            std::string::npos)
      << bad.error().message;
}

}  // namespace
}  // namespace posewatch
