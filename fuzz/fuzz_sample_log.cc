// A capture log, spool or recording as it is read back (resumed takes,
// --source replay:), every sample through the checks a resumed take makes.
#include <cstddef>
#include <cstdint>

#include "proto/sample_log.h"
#include "proto/wire_convert.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  posewatch::Result<posewatch::SampleLog> log =
      posewatch::ParseSampleLog({reinterpret_cast<const char*>(data), size}, "fuzz.pwlog");
  if (!log) return 0;
  for (const auto& b : log->batches) {
    for (const auto& s : b.samples()) (void)posewatch::ValidateSample(s);
  }
  return 0;
}
