#pragma once
// Where tests find the shared motion capture and the shipped mappings, and a
// scratch folder per test.

#include <filesystem>
#include <string>

namespace posewatch::testing {

std::filesystem::path MocapDir();     // ../shared/mocap; fails the test when absent
std::filesystem::path SisfallDir();   // ../shared/sisfall; the same
std::filesystem::path SkeletonDir();  // skeletons/ of this repository
// A CA and a server certificate for 127.0.0.1 and localhost in DIR (ca.pem,
// server.pem, server.key), made by scripts/make-certs.sh; returns the
// server certificate's SHA-256 (empty, and a test failure, if it failed).
std::string MakeCertificates(const std::filesystem::path& dir);

// A fresh empty folder, removed when the object goes.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace posewatch::testing
