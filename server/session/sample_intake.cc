#include "server/session/sample_intake.h"

#include <algorithm>

#include "proto/wire_convert.h"

namespace posewatch {

Result<uint64_t> SampleIntake::Admit(const wire::SampleBatch& batch, wire::SampleBatch* fresh) {
  SampleIntake next = *this;
  const int first_fresh = fresh->samples_size();
  uint64_t duplicates = 0;
  auto refuse = [&](const std::string& why) -> Result<uint64_t> {
    fresh->mutable_samples()->DeleteSubrange(first_fresh, fresh->samples_size() - first_fresh);
    return Error{why};
  };
  for (const wire::SensorSample& s : batch.samples()) {
    if (Status v = ValidateSample(s); !v) return refuse(v.error().message);
    uint64_t& last = next.last_[s.site()];
    // Named only for an error: the intake allocates nothing per sample.
    const auto where = [&s] {
      return "sample (" + std::string(SiteName(SensorSite(s.site()))) + ", sequence " +
             std::to_string(s.sequence()) + "): ";
    };
    if (s.sequence() <= last) {
      ++duplicates;  // resent after a reconnect: already here
      continue;
    }
    if (!worn_[s.site()])
      return refuse(where() + "no remote at that site was declared in the hello");
    if (s.sequence() != last + 1) {
      return refuse(where() + "sequence jumps from " + std::to_string(last) + " (expected " +
                    std::to_string(last + 1) + ")");
    }
    if (next.newest_us_ >= 0) {
      const double ahead = (s.host_time_us() - next.newest_us_) * 1e-6;
      if (ahead > limits_.max_ahead_seconds) {
        return refuse(where() + "host_time_us " + std::to_string(s.host_time_us()) + " is " +
                      std::to_string(ahead) + " s ahead of the take's newest sample");
      }
    }
    last = s.sequence();
    next.newest_us_ = std::max(next.newest_us_, s.host_time_us());
    *fresh->add_samples() = s;
  }
  *this = next;
  return duplicates;
}

void SampleIntake::Restore(int site, uint64_t sequence, int64_t host_time_us) {
  last_[site] = std::max(last_[site], sequence);
  if (host_time_us >= 0) newest_us_ = std::max(newest_us_, host_time_us);
}

}  // namespace posewatch
