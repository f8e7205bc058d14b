#pragma once
// The session's jitter buffer: the remotes' streams, each in order but
// arriving at their own pace, merged into sensor frames on a fixed grid of
// the capture node's host time. A tick takes the samples within half a
// period of it and is emitted once every live remote has sent its sample of
// that window, or once it is MAX_DELAY old compared with the newest sample
// of any remote; a remote that lags by more than LOST_AFTER
// is treated as gone (its site is missing from the frames) until it sends
// again. Ticks with no sample in their window are skipped, so the work is
// bounded by the samples, whatever their timestamps.

#include <deque>

#include "server/reconstruction/sensor_aligner.h"

namespace posewatch {

struct MergerOptions {
  double rate = 100;        // frames per second
  double max_delay = 0.1;   // s
  double lost_after = 0.5;  // s
};

struct MergedFrame {
  SensorInput input;         // time: seconds since the stream's first sample
  int64_t sent_time_us = 0;  // newest batch send time of the samples in it
  int64_t received_us = 0;   // when the newest of them reached the server (its steady clock)
  int64_t host_time_us = 0;  // the tick on the capture node's clock
  RemoteHealth health;       // from each remote's latest sample
};

class StreamMerger {
 public:
  explicit StreamMerger(const MergerOptions& options) : options_(options) {}

  void Add(int site, int64_t host_time_us, const SensorReading& reading, int64_t sent_time_us,
           const SampleHealth& health = {}, int64_t received_us = 0);
  // Calls EMIT(const MergedFrame&) for every tick that is ready.
  template <class Emit>
  void Drain(Emit&& emit) {
    while (Ready(false)) emit(Tick());
  }
  // The end of a stream: everything left.
  template <class Emit>
  void Flush(Emit&& emit) {
    while (Ready(true)) emit(Tick());
  }
  // Sites that sent within LOST_AFTER of the newest sample.
  SiteMask live() const;
  SiteMask seen() const { return seen_; }
  double newest_seconds() const { return started_ ? (newest_us_ - start_us_) * 1e-6 : 0; }

 private:
  struct Pending {
    int64_t time_us;
    SensorReading reading;
    int64_t sent_us;
    SampleHealth health;
    int64_t received_us;
  };
  int64_t TickTime() const {
    return start_us_ + static_cast<int64_t>(ticks_ * 1e6 / options_.rate);
  }
  bool Ready(bool flushing);
  const MergedFrame& Tick();

  MergerOptions options_;
  bool started_ = false;
  int64_t start_us_ = 0, newest_us_ = 0;
  long long ticks_ = 0;
  std::array<std::deque<Pending>, kSensorSiteCount> queues_;
  std::array<int64_t, kSensorSiteCount> site_newest_{};
  SiteMask seen_;
  MergedFrame out_;
};

}  // namespace posewatch
