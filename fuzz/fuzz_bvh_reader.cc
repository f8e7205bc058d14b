// A BVH file as posewatch-db, posewatch-eval and the viewer's --replay read it.
#include <cstddef>
#include <cstdint>

#include "common/bvh/bvh_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)posewatch::ParseBvh({reinterpret_cast<const char*>(data), size}, "fuzz.bvh");
  return 0;
}
