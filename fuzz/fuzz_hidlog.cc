// A hidlog script (--source hidlog:FILE), and the Wii Remote driver run
// over whatever it scripts.
#include <cstddef>
#include <cstdint>

#include "capture_node/hid/scripted_transport.h"
#include "capture_node/wiimote/wiimote_driver.h"

using namespace posewatch;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Result<ScriptedTransport> t =
      ScriptedTransport::Parse({reinterpret_cast<const char*>(data), size}, "fuzz.hidlog");
  if (!t) return 0;
  WiimoteDriver driver(&*t, 0x1);
  if (!driver.Initialize()) return 0;
  WiimoteSample sample;
  for (int i = 0; i < 1000 && !t->finished(); ++i) {
    Result<PollResult> r = driver.Poll(0, &sample);
    if (!r || *r == PollResult::kGone) break;
  }
  return 0;
}
