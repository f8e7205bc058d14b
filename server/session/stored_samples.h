#pragma once
// A fingerprint of each sample the take stored under the newest sequences of
// each site. A resend carries the very sample that was stored, so a
// "duplicate" that differs was made by another device sending under this
// node's credential and run (a stolen token): taking it for a resend would
// acknowledge the real sample without storing it. Samples older than the
// window cannot be compared and count as resends.

#include <array>
#include <cstdint>
#include <vector>

#include "common/sensors/sensor_sites.h"
#include "proto/posewatch.pb.h"

namespace posewatch {

class StoredSamples {
 public:
  // Per site: 10 s at 100 Hz, more than a stalled link leaves unacknowledged.
  static constexpr uint64_t kWindow = 1024;

  // Whether what is stored under S's site and sequence is known and differs from S.
  bool Conflicts(const wire::SensorSample& s) const;
  // S (of a valid site) is stored.
  void Remember(const wire::SensorSample& s);
  void Clear();

 private:
  struct Entry {
    uint64_t sequence = 0;  // 0: empty
    uint64_t fingerprint = 0;
  };
  // Each site's ring, indexed by sequence modulo the window; made on the
  // site's first sample, so a session holds rings only for the remotes worn.
  std::array<std::vector<Entry>, kSensorSiteCount> rings_;
};

}  // namespace posewatch
