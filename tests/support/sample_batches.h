#pragma once
// Sample batches as a capture node sends them, for the server's tests.

#include "proto/wire_convert.h"

namespace posewatch::testing {

// COUNT chest samples from sequence FIRST at 100 Hz, upright, ACCEL_X along x.
inline wire::SampleBatch Chest(uint64_t first, int count, float accel_x = 0) {
  wire::SampleBatch b;
  for (int i = 0; i < count; ++i) {
    wire::SensorSample* s = b.add_samples();
    s->set_site(static_cast<uint32_t>(SensorSite::kChest));
    s->set_sequence(first + i);
    s->set_host_time_us(1'000'000 + static_cast<int64_t>(first + i) * 10'000);
    SensorReading r;
    r.accel = {accel_x, 9.81, 0};
    ReadingToWire(r, s);
  }
  return b;
}

}  // namespace posewatch::testing
