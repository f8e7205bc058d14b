#include "server/session/sample_intake.h"

#include <algorithm>

#include "proto/wire_convert.h"

namespace posewatch {

Admission SampleIntake::Admit(const wire::SampleBatch& batch, const StoredSamples& stored,
                              wire::SampleBatch* fresh) {
  SampleIntake next = *this;
  const int first_fresh = fresh->samples_size();
  Admission result;
  auto refuse = [&](Admission::Refusal refusal, const std::string& why) {
    fresh->mutable_samples()->DeleteSubrange(first_fresh, fresh->samples_size() - first_fresh);
    return Admission{refusal, why, 0};
  };
  constexpr Admission::Refusal kInvalid = Admission::Refusal::kInvalid;
  for (const wire::SensorSample& s : batch.samples()) {
    if (Status v = ValidateSample(s); !v) return refuse(kInvalid, v.error().message);
    uint64_t& last = next.last_[s.site()];
    // Named only for an error: the intake allocates nothing per sample.
    const auto where = [&s] {
      return "sample (" + std::string(SiteName(SensorSite(s.site()))) + ", sequence " +
             std::to_string(s.sequence()) + "): ";
    };
    if (s.sequence() <= last) {
      if (stored.Conflicts(s)) {
        return refuse(Admission::Refusal::kConflict,
                      where() + "differs from the sample stored under that sequence");
      }
      ++result.duplicates;  // resent after a reconnect: already here
      continue;
    }
    if (!worn_[s.site()])
      return refuse(kInvalid, where() + "no remote at that site was declared in the hello");
    if (s.sequence() != last + 1) {
      return refuse(kInvalid, where() + "sequence jumps from " + std::to_string(last) +
                                  " (expected " + std::to_string(last + 1) + ")");
    }
    if (next.newest_us_ >= 0) {
      const double ahead = (s.host_time_us() - next.newest_us_) * 1e-6;
      if (ahead > limits_.max_ahead_seconds) {
        return refuse(kInvalid, where() + "host_time_us " + std::to_string(s.host_time_us()) +
                                    " is " + std::to_string(ahead) +
                                    " s ahead of the take's newest sample");
      }
    }
    last = s.sequence();
    next.newest_us_ = std::max(next.newest_us_, s.host_time_us());
    *fresh->add_samples() = s;
  }
  *this = next;
  return result;
}

void SampleIntake::Restore(int site, uint64_t sequence, int64_t host_time_us) {
  last_[site] = std::max(last_[site], sequence);
  if (host_time_us >= 0) newest_us_ = std::max(newest_us_, host_time_us);
}

void SampleIntake::Restore(const SampleIntake& read) {
  for (int site = 0; site < kSensorSiteCount; ++site)
    last_[site] = std::max(last_[site], read.last_[site]);
  newest_us_ = std::max(newest_us_, read.newest_us_);
}

}  // namespace posewatch
