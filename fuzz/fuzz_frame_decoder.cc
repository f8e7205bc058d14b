// The bytes a peer sends, as the server's connections take them: framed
// envelopes in pieces of any size, each message through the checks a
// session makes before anything uses it.
#include <cstddef>
#include <cstdint>

#include "proto/framing.h"
#include "proto/wire_convert.h"
#include "server/session/sample_intake.h"

using namespace posewatch;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FrameDecoder decoder;
  decoder.set_max_frame(size > 0 && data[0] & 1 ? 4096 : kMaxFrameBytes);
  SampleIntake intake;
  StoredSamples stored;
  // The first byte picks the piece size, so frames split across reads are covered.
  const size_t piece = size > 0 ? 1 + data[0] % 64 : 1;
  wire::Envelope e;
  for (size_t at = size > 0 ? 1 : 0; at < size; at += piece) {
    decoder.Feed(std::span<const uint8_t>(data + at, std::min(piece, size - at)));
    for (;;) {
      Result<bool> next = decoder.Next(&e);
      if (!next) return 0;  // the connection would be closed
      if (!*next) break;
      if (e.has_samples()) {
        wire::SampleBatch fresh;
        if (intake.Admit(e.samples(), stored, &fresh)) {
          for (const wire::SensorSample& s : fresh.samples()) stored.Remember(s);
        }
      }
    }
  }
  return 0;
}
