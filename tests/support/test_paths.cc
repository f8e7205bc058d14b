#include "tests/support/test_paths.h"

#include <unistd.h>

#include <atomic>

#include <gtest/gtest.h>

namespace posewatch::testing {

std::filesystem::path MocapDir() {
  const std::filesystem::path dir = POSEWATCH_MOCAP_DIR;
  EXPECT_TRUE(std::filesystem::is_directory(dir))
      << "the shared motion capture is expected at " << dir;
  return dir;
}

std::filesystem::path SkeletonDir() {
  return POSEWATCH_SKELETON_DIR;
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
