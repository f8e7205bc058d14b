// A SisFall trial as posewatch-capture's sisfall source and posewatch-falls read it.
#include <cstddef>
#include <cstdint>

#include "common/sisfall/sisfall_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  posewatch::Result<posewatch::SisfallTrial> t =
      posewatch::ParseSisfallTrial({reinterpret_cast<const char*>(data), size}, "F01_SA01_R01.txt");
  if (t) (void)posewatch::WaistReadings(*t, 100);
  return 0;
}
