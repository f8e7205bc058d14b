#include "common/sisfall/sisfall_file.h"

#include <fstream>

#include <gtest/gtest.h>

#include <glm/gtc/constants.hpp>

#include "common/sensors/wiimote_constants.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

using testing::ScratchDir;
using testing::SisfallDir;

std::filesystem::path Write(const ScratchDir& dir, const std::string& name,
                            const std::string& text) {
  const std::filesystem::path p = dir.path() / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

std::string ErrorOf(const std::filesystem::path& p) {
  Result<SisfallTrial> t = ReadSisfallTrial(p);
  return t ? "" : t.error().message;
}

TEST(SisfallFile, ReadsASharedTrialWithTheAuthorsConversion) {
  Result<SisfallTrial> t = ReadSisfallTrial(SisfallDir() / "SA01" / "F01_SA01_R01.txt");
  ASSERT_TRUE(t.ok()) << t.error().message;
  EXPECT_EQ(t->accel.size(), 3000u);  // 15 s at 200 Hz
  // The first line: "  -9,-257, -25,  84, 247,  27,-120,-987,  63;"
  const double per_count = 32.0 / 8192.0 * wiimote::kStandardGravity;
  EXPECT_NEAR(t->accel[0].x, -9 * per_count, 1e-9);
  EXPECT_NEAR(t->accel[0].y, -257 * per_count, 1e-9);
  EXPECT_NEAR(t->gyro[0].x, 84 * 4000.0 / 65536.0 * glm::pi<double>() / 180, 1e-9);
  EXPECT_NEAR(t->gyro[0].z, 27 * 4000.0 / 65536.0 * glm::pi<double>() / 180, 1e-9);
}

TEST(SisfallFile, NamesSayCodeSubjectAndTrial) {
  Result<SisfallName> n = ParseSisfallName("x/F07_SE03_R04.txt");
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(n->code, "F07");
  EXPECT_EQ(n->subject, "SE03");
  EXPECT_EQ(n->group(), "SE");
  EXPECT_EQ(n->trial, 4);
  EXPECT_TRUE(n->fall());
  EXPECT_FALSE(ParseSisfallName("D01_SA01_R01.txt")->fall());
  for (const char* bad : {"Readme.txt", "F01_SA01_R01.csv", "X01_SA01_R01.txt", "F01_ZZ01_R01.txt",
                          "F01_SA01_01.txt", "F01_SA01_Rx.txt"}) {
    EXPECT_FALSE(ParseSisfallName(bad).ok()) << bad;
  }
}

TEST(SisfallFile, BadInputIsAnErrorNamingFileAndLine) {
  ScratchDir dir;
  const std::string good = "  -9,-257, -25,  84, 247,  27,-120,-987,  63;\r\n";
  EXPECT_EQ(ErrorOf(Write(dir, "empty.txt", "")),
            (dir.path() / "empty.txt").string() + ":1: no samples");
  EXPECT_NE(ErrorOf(Write(dir, "eight.txt", good + "1,2,3,4,5,6,7,8;\r\n"))
                .find("eight.txt:2: expected 9 values, found 8"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write(dir, "ten.txt", good + good + "1,2,3,4,5,6,7,8,9,10;\r\n"))
                .find("ten.txt:3: more than 9 values"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write(dir, "word.txt", "1,2,x3,4,5,6,7,8,9;\r\n"))
                .find("word.txt:1: value 3 ('x3') is not an integer"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write(dir, "truncated.txt", good + good + "  -9,-25"))
                .find("truncated.txt:3: a sample line ends in ';' (is the file truncated?)"),
            std::string::npos);
  EXPECT_NE(ErrorOf(dir.path() / "missing.txt").find("missing.txt"), std::string::npos);
  // Blank lines (one shared file ends in one) are no samples and no error.
  Result<SisfallTrial> t = ReadSisfallTrial(Write(dir, "blank.txt", good + " \r\n\r\n" + good));
  ASSERT_TRUE(t.ok()) << t.error().message;
  EXPECT_EQ(t->accel.size(), 2u);
}

TEST(SisfallFile, TheWaistRemoteStandsUprightInThePelvisFrameAtTheStreamRate) {
  Result<SisfallTrial> t = ReadSisfallTrial(SisfallDir() / "SA01" / "D07_SA01_R01.txt");
  ASSERT_TRUE(t.ok()) << t.error().message;
  const std::vector<SensorReading> r = WaistReadings(*t, 100);
  EXPECT_EQ(r.size(), t->accel.size() / 2);
  // Standing at the start: the force points up the pelvis (+y), about 1 g,
  // and the trunk's up (+y) is near the world's.
  const glm::dvec3 up = r[50].orientation * glm::dvec3(0, 1, 0);
  EXPECT_GT(r[50].accel.y / glm::length(r[50].accel), 0.9);
  EXPECT_NEAR(glm::length(r[50].accel) / wiimote::kStandardGravity, 1.0, 0.15);
  EXPECT_GT(up.y, std::cos(glm::radians(25.0)));
  // Each output sample averages the two inputs of its period.
  const glm::dvec3 a0(t->accel[0].x, -t->accel[0].y, -t->accel[0].z);
  const glm::dvec3 a1(t->accel[1].x, -t->accel[1].y, -t->accel[1].z);
  EXPECT_NEAR(glm::length(r[0].accel - (a0 + a1) / 2.0), 0, 1e-9);
}

TEST(SisfallFile, FoldersAreSearchedForTrialsInOrder) {
  Result<std::vector<std::filesystem::path>> all = FindSisfallTrials(SisfallDir() / "SE01");
  ASSERT_TRUE(all.ok()) << all.error().message;
  EXPECT_GT(all->size(), 40u);
  EXPECT_TRUE(std::is_sorted(all->begin(), all->end()));
  ScratchDir dir;
  EXPECT_FALSE(FindSisfallTrials(dir.path()).ok());
  EXPECT_NE(FindSisfallTrials(dir.path() / "nothere").error().message.find("no such file"),
            std::string::npos);
}

}  // namespace
}  // namespace posewatch
