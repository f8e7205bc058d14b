#pragma once
// What one take admits from its capture node, sample by sample: each sample
// valid on its own (ValidateSample), and in step with the stream. Per site,
// sequences follow on from the last one without a gap (a resend repeats what
// is here and is counted as a duplicate, unless it differs from what was
// stored under its sequence: StoredSamples), and a host time at most MAX_AHEAD
// past the take's newest (so every time difference the session computes
// stays small; a jump costs the merger one step). Earlier times are taken:
// the merger folds a late sample into its next frame, and refusing it would
// let one sample stamped ahead shut out every true one after it. The state is
// a small value, so a session can keep a copy of what is durably stored and
// go back to it when a write fails.

#include <array>

#include <string>

#include "common/sensors/sensor_input.h"
#include "proto/posewatch.pb.h"
#include "server/session/stored_samples.h"

namespace posewatch {

struct IntakeLimits {
  double max_ahead_seconds = 86'400;  // every remote gone for up to a day, then back
};

// What Admit made of a batch: how many resends it held, or why it is refused.
struct Admission {
  enum class Refusal {
    kNone,
    kInvalid,   // a sample is not valid, or not in step with its stream
    kConflict,  // a resend differs from the sample stored under its sequence
  };
  Refusal refusal = Refusal::kNone;
  std::string why;  // names the sample and the field
  uint64_t duplicates = 0;
  explicit operator bool() const { return refusal == Refusal::kNone; }
};

class SampleIntake {
 public:
  // WORN: the sites samples may come from (the remotes the node declared).
  explicit SampleIntake(IntakeLimits limits = {}, SiteMask worn = SiteMask().set())
      : limits_(limits), worn_(worn) {}

  // Checks every sample of BATCH in order against the intake and what is
  // STORED, and appends the new ones to FRESH. On the first bad sample it
  // refuses, naming it, and leaves the intake as it was: a batch is admitted
  // whole or not at all.
  Admission Admit(const wire::SampleBatch& batch, const StoredSamples& stored,
                  wire::SampleBatch* fresh);

  // From now on samples may come from WORN (the positions stay).
  void Wear(SiteMask worn) { worn_ = worn; }

  // The highest sequence admitted per site (0: none).
  uint64_t sequence(int site) const { return last_[site]; }
  // For positions read back from a recording: SITE holds up to SEQUENCE, at
  // HOST_TIME_US (-1: the sample was not valid, and does not set the clock).
  void Restore(int site, uint64_t sequence, int64_t host_time_us);
  // What READ restored (a scan of stored samples made elsewhere): its
  // positions and clock, where ahead of this one's; the limits and the sites
  // worn stay this intake's.
  void Restore(const SampleIntake& read);

 private:
  IntakeLimits limits_;
  SiteMask worn_;
  std::array<uint64_t, kSensorSiteCount> last_{};
  int64_t newest_us_ = -1;  // -1: nothing admitted yet
};

}  // namespace posewatch
