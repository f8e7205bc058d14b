#include "tests/support/test_paths.h"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>

namespace posewatch::testing {

std::filesystem::path MocapDir() {
  const std::filesystem::path dir = POSEWATCH_MOCAP_DIR;
  EXPECT_TRUE(std::filesystem::is_directory(dir))
      << "the shared motion capture is expected at " << dir;
  return dir;
}

std::filesystem::path SisfallDir() {
  const std::filesystem::path dir = POSEWATCH_SISFALL_DIR;
  EXPECT_TRUE(std::filesystem::is_directory(dir)) << "SisFall is expected at " << dir;
  return dir;
}

std::filesystem::path SkeletonDir() {
  return POSEWATCH_SKELETON_DIR;
}

std::string MakeCertificates(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  const std::string command = std::string(POSEWATCH_SOURCE_DIR) + "/scripts/make-certs.sh '" +
                              dir.string() + "' > '" + dir.string() + "/fingerprint'";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  std::ifstream in(dir / "fingerprint");
  std::string fingerprint;
  std::getline(in, fingerprint);
  EXPECT_EQ(fingerprint.size(), 64u) << "no fingerprint from " << command;
  return fingerprint;
}

ScratchDir::ScratchDir() {
  static std::atomic<int> counter{0};
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  path_ = std::filesystem::temp_directory_path() /
          ("posewatch-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + "-" +
           (info != nullptr ? info->name() : "x"));
  std::filesystem::remove_all(path_);
  std::filesystem::create_directories(path_);
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

}  // namespace posewatch::testing
