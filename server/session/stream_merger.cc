#include "server/session/stream_merger.h"

#include <cmath>
#include <limits>

namespace posewatch {

void StreamMerger::Add(int site, int64_t host_time_us, const SensorReading& reading,
                       int64_t sent_time_us, const SampleHealth& health, int64_t received_us) {
  if (!started_) {
    started_ = true;
    start_us_ = newest_us_ = host_time_us;
  }
  // Late samples (behind an emitted tick) still update the reading.
  queues_[site].push_back({host_time_us, reading, sent_time_us, health, received_us});
  site_newest_[site] = std::max(site_newest_[site], host_time_us);
  newest_us_ = std::max(newest_us_, host_time_us);
  seen_.set(site);
}

SiteMask StreamMerger::live() const {
  SiteMask m;
  const int64_t lost_us = static_cast<int64_t>(options_.lost_after * 1e6);
  for (int s = 0; s < kSensorSiteCount; ++s) {
    if (seen_[s] && newest_us_ - site_newest_[s] <= lost_us) m.set(s);
  }
  return m;
}

bool StreamMerger::Ready(bool flushing) {
  if (!started_) return false;
  // Ticks whose window holds no sample are skipped, not emitted empty: so
  // frames never outnumber samples, and a stream that resumes after a gap
  // (or a timestamp far ahead) costs one step, not a frame per tick.
  int64_t earliest = std::numeric_limits<int64_t>::max();
  for (const auto& q : queues_) {
    if (!q.empty()) earliest = std::min(earliest, q.front().time_us);
  }
  if (earliest == std::numeric_limits<int64_t>::max()) return false;
  const int64_t half = static_cast<int64_t>(0.5e6 / options_.rate);
  if (earliest > TickTime() + half) {
    ticks_ = std::max(ticks_ + 1, static_cast<long long>(std::ceil((earliest - half - start_us_) *
                                                                   1e-6 * options_.rate)));
    while (TickTime() + half < earliest) ++ticks_;
  }
  if (flushing) return true;
  // A tick takes the samples within half a period of it: it is complete once
  // every live remote has sent its sample of that window, or overdue once
  // the newest sample is far past it.
  const int64_t tick = TickTime();
  if (newest_us_ - tick > static_cast<int64_t>(options_.max_delay * 1e6)) return true;
  const SiteMask live_sites = live();
  for (int s = 0; s < kSensorSiteCount; ++s) {
    if (live_sites[s] && site_newest_[s] <= tick - half) return false;
  }
  return newest_us_ > tick - half;
}

const MergedFrame& StreamMerger::Tick() {
  const int64_t window_end = TickTime() + static_cast<int64_t>(0.5e6 / options_.rate);
  out_.input.time = (TickTime() - start_us_) * 1e-6;
  out_.host_time_us = TickTime();
  out_.input.present.reset();
  for (int s = 0; s < kSensorSiteCount; ++s) {
    auto& q = queues_[s];
    while (!q.empty() && q.front().time_us <= window_end) {
      out_.input.readings[s] = q.front().reading;
      out_.sent_time_us = std::max(out_.sent_time_us, q.front().sent_us);
      out_.received_us = std::max(out_.received_us, q.front().received_us);
      out_.input.present.set(s);
      out_.health.Set(s, q.front().health);
      q.pop_front();
    }
  }
  ++ticks_;
  return out_;
}

}  // namespace posewatch
