#include "server/eval/sisfall_evaluation.h"

#include <fstream>

#include <gtest/gtest.h>

#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

using testing::ScratchDir;
using testing::SisfallDir;

// A few shared trials, through the source's conversion and the live monitor.
TEST(SisfallEvaluation, RealFallsAlertAndDailyActivitiesDoNot) {
  ScratchDir dir;
  for (const char* f : {"SA01/F01_SA01_R01.txt", "SA02/F05_SA02_R02.txt", "SA01/F13_SA01_R01.txt",
                        "SA02/D13_SA02_R01.txt", "SE01/D07_SE01_R01.txt", "SE02/D14_SE02_R01.txt",
                        "SA01/D18_SA01_R01.txt"}) {
    std::filesystem::copy_file(SisfallDir() / f, dir.path() / std::filesystem::path(f).filename());
  }
  SisfallEvalOptions o;
  o.folders = {dir.path()};
  Result<SisfallReport> r = EvaluateSisfall(o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->files.size(), 7u);
  for (const SisfallFile& f : r->files) {
    EXPECT_TRUE(f.skipped.empty()) << f.file << ": " << f.skipped;
    EXPECT_EQ(f.fall_alerted(), f.expected_fall) << f.file;
    if (f.expected_fall) {
      EXPECT_LT(f.alert_delay_s, 3.0) << f.file;
    }
  }
  EXPECT_EQ(r->overall.falls, 3);
  EXPECT_DOUBLE_EQ(r->overall.sensitivity(), 1.0);
  EXPECT_DOUBLE_EQ(r->overall.specificity(), 1.0);
  EXPECT_EQ(r->by_group.at("SE").adls, 2);
  auto has = [](const SisfallFile& f, Posture p) {
    for (const PostureSegment& s : f.postures) {
      if (s.posture == p) return true;
    }
    return false;
  };
  for (const SisfallFile& f : r->files) {
    if (f.code == "D13" || f.code == "D14") {
      EXPECT_TRUE(has(f, Posture::kLying)) << f.file;
    }
    if (f.code == "D18") {
      EXPECT_FALSE(has(f, Posture::kLying)) << f.file;
    }
  }
}

// SA01 sits with the belt as upright as it stands (about 5 degrees): the
// leans around it tell the sitting. Stairs lean at the landings, walking.
TEST(SisfallEvaluation, SittingIsFoundWhateverTheBeltsTilt) {
  SisfallEvalOptions o;
  o.folders = {SisfallDir() / "SA01/D07_SA01_R01.txt", SisfallDir() / "SA02/D06_SA02_R03.txt"};
  Result<SisfallReport> r = EvaluateSisfall(o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->files.size(), 2u);
  const std::vector<PostureSegment>& chair = r->files[0].postures;
  ASSERT_EQ(chair.size(), 3u);
  EXPECT_EQ(chair[1].posture, Posture::kSitting);
  // Sat down 2.2-4.0 s, stood up 8.0-9.8 s: at the leans' peaks.
  EXPECT_NEAR(chair[1].start, 3.0, 0.3);
  EXPECT_NEAR(chair[1].end, 8.9, 0.3);
  ASSERT_FALSE(r->files[1].postures.empty());
  for (const PostureSegment& s : r->files[1].postures) {
    EXPECT_EQ(s.posture, Posture::kUpright) << "stairs, at " << s.start;
  }
}

TEST(SisfallEvaluation, ABadFileIsSkippedWithItsReasonAndTheRestGoOn) {
  ScratchDir dir;
  std::filesystem::copy_file(SisfallDir() / "SA01/F01_SA01_R01.txt",
                             dir.path() / "F01_SA01_R01.txt");
  std::ofstream(dir.path() / "D01_SA01_R01.txt") << "1,2,3,4,5,6,7,8;\r\n";
  std::ofstream(dir.path() / "D02_SA01_R01.txt") << "";
  std::ofstream(dir.path() / "D03_SA01_R01.txt") << "1,2,3,4,5,6,7,8,9;\r\n";  // half a sample
  SisfallEvalOptions o;
  o.folders = {dir.path()};
  Result<SisfallReport> r = EvaluateSisfall(o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->files.size(), 4u);
  EXPECT_EQ(r->skipped, 3);
  EXPECT_NE(r->files[0].skipped.find("D01_SA01_R01.txt:1: expected 9 values, found 8"),
            std::string::npos);
  EXPECT_NE(r->files[1].skipped.find("D02_SA01_R01.txt:1: no samples"), std::string::npos);
  EXPECT_NE(r->files[2].skipped.find("D03_SA01_R01.txt: too short"), std::string::npos);
  EXPECT_TRUE(r->files[3].skipped.empty());
  EXPECT_EQ(r->overall.falls_detected, 1);
  EXPECT_EQ(r->overall.adls, 0);  // the skipped ones are not counted
}

}  // namespace
}  // namespace posewatch
