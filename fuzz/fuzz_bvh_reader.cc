// A BVH file as posewatch-db, posewatch-eval and the viewer's --replay read
// it whole, and as the server's replay reads it a frame at a time: the two
// agree on every file the whole-file reader takes.
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "common/bvh/bvh_frame_reader.h"
#include "common/bvh/bvh_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  posewatch::Result<posewatch::Take> take = posewatch::ParseBvh(text, "fuzz.bvh");
  // A file in memory: the reader opens it by its name.
  static const int fd = memfd_create("fuzz.bvh", 0);
  static const std::filesystem::path path = "/proc/self/fd/" + std::to_string(fd);
  if (fd < 0 || ftruncate(fd, 0) != 0 ||
      pwrite(fd, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
    return 0;
  }
  posewatch::Result<posewatch::BvhFrameReader> frames = posewatch::BvhFrameReader::Open(path);
  if (!take) return 0;  // the frame reader may take more (it reads a frame when asked)
  if (!frames || frames->frame_count() != take->frame_count ||
      frames->skeleton().channel_count != take->skeleton.channel_count) {
    std::abort();
  }
  std::vector<double> values(static_cast<size_t>(take->skeleton.channel_count));
  for (int f = 0; f < take->frame_count; ++f) {
    const std::span<const double> want = take->Frame(f);
    if (!frames->Read(f, values) || !std::equal(values.begin(), values.end(), want.begin()))
      std::abort();
  }
  return 0;
}
