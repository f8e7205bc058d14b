// A skeleton mapping file (skeletons/*.toml), as every program reads it.
#include <cstddef>
#include <cstdint>

#include "common/skeleton/skeleton_mapping.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)posewatch::ParseMapping({reinterpret_cast<const char*>(data), size}, "fuzz.toml");
  return 0;
}
