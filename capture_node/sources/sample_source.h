#pragma once
// Where a capture node's samples come from: real remotes, a simulated take
// or a replayed capture log. A source fills in site, timestamps, readings,
// buttons and flags; the uplink numbers the samples.

#include <vector>

#include "common/sensors/sensor_input.h"
#include "common/util/result.h"
#include "proto/posewatch.pb.h"

namespace posewatch {

class SampleSource {
 public:
  virtual ~SampleSource() = default;
  // Appends the samples that are due now. Returns false once the source
  // has nothing more to give (the end of a take or log).
  virtual Result<bool> Poll(std::vector<wire::SensorSample>* out) = 0;
  // Seconds until the next sample is due (how long the node may sleep).
  virtual double Idle() const = 0;
  // The sites it has remotes at: what the node tells the server it wears.
  virtual SiteMask Sites() const = 0;
};

}  // namespace posewatch
