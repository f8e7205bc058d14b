#pragma once
// What one take admits from its capture node, sample by sample: each sample
// valid on its own (ValidateSample), and in step with the stream. Per site,
// sequences follow on from the last one without a gap (a resend repeats what
// is here and is counted as a duplicate), and host times stay within a
// window of the take's newest: at most MAX_BEHIND earlier, at most MAX_AHEAD
// later. The state is a small value, so a session can keep a copy of what is
// durably stored and go back to it when a write fails.

#include <array>

#include "common/sensors/sensor_sites.h"
#include "common/util/result.h"
#include "proto/posewatch.pb.h"

namespace posewatch {

struct IntakeLimits {
  double max_behind_seconds = 10;     // the node's clock is monotonic; this is jitter room
  double max_ahead_seconds = 86'400;  // every remote gone for up to a day, then back
};

class SampleIntake {
 public:
  explicit SampleIntake(IntakeLimits limits = {}) : limits_(limits) {}

  // Checks every sample of BATCH in order and appends the new ones to FRESH.
  // On the first bad sample it returns an error naming it and leaves the
  // intake as it was: a batch is admitted whole or not at all.
  Result<uint64_t> Admit(const wire::SampleBatch& batch, wire::SampleBatch* fresh);

  // The highest sequence admitted per site (0: none).
  uint64_t sequence(int site) const { return last_[site].sequence; }
  // For positions read back from a recording: SITE holds up to SEQUENCE.
  void Restore(int site, uint64_t sequence, int64_t host_time_us);

 private:
  struct Last {
    uint64_t sequence = 0;
    int64_t host_time_us = 0;
  };
  IntakeLimits limits_;
  std::array<Last, kSensorSiteCount> last_{};
  int64_t newest_us_ = -1;  // -1: nothing admitted yet
};

}  // namespace posewatch
