#include "server/session/stored_samples.h"

#include <xxhash.h>

#include <cstring>

namespace posewatch {
namespace {

// Every field a remote's reading carries, as bits: a resend is bit for bit
// the sample that was stored.
uint64_t Fingerprint(const wire::SensorSample& s) {
  std::array<uint32_t, 21> words{};
  const auto put = [&words](size_t at, auto value) {
    static_assert(sizeof value == 4 || sizeof value == 8);
    std::memcpy(&words[at], &value, sizeof value);
  };
  put(0, s.device_time_us());
  put(2, s.host_time_us());
  put(4, s.accel().x());
  put(5, s.accel().y());
  put(6, s.accel().z());
  put(7, s.gyro().x());
  put(8, s.gyro().y());
  put(9, s.gyro().z());
  put(10, s.orientation().w());
  put(11, s.orientation().x());
  put(12, s.orientation().y());
  put(13, s.orientation().z());
  put(14, s.buttons());
  put(15, s.flags());
  put(16, s.battery());
  put(17, static_cast<uint32_t>(s.has_accel()));
  put(18, static_cast<uint32_t>(s.has_gyro()));
  put(19, static_cast<uint32_t>(s.has_orientation()));
  put(20, s.site());
  return XXH3_64bits(words.data(), sizeof words);
}

}  // namespace

bool StoredSamples::Conflicts(const wire::SensorSample& s) const {
  if (s.site() >= rings_.size()) return false;
  const std::vector<Entry>& ring = rings_[s.site()];
  if (ring.empty()) return false;
  const Entry& e = ring[s.sequence() % kWindow];
  return e.sequence == s.sequence() && e.fingerprint != Fingerprint(s);
}

void StoredSamples::Remember(const wire::SensorSample& s) {
  if (s.site() >= rings_.size()) return;
  std::vector<Entry>& ring = rings_[s.site()];
  if (ring.empty()) ring.resize(kWindow);
  ring[s.sequence() % kWindow] = {s.sequence(), Fingerprint(s)};
}

void StoredSamples::Clear() {
  for (std::vector<Entry>& ring : rings_) ring = std::vector<Entry>();
}

}  // namespace posewatch
