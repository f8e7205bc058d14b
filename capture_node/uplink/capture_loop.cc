#include "capture_node/uplink/capture_loop.h"

namespace posewatch {

Result<CaptureResult> RunCapture(SampleSource* source, Spool* spool, SampleLogWriter* record,
                                 const UplinkOptions& options, const Uplink::Logger& log,
                                 const volatile std::sig_atomic_t* stop) {
  asio::io_context io;
  Uplink uplink(io, options, spool, log);
  uplink.Start();
  CaptureResult result;
  std::vector<wire::SensorSample> samples;
  bool more = true;
  while (!*stop && !uplink.done() && !uplink.refused()) {
    if (more) {
      samples.clear();
      Result<bool> r = source->Poll(&samples);
      if (!r) return r.error();
      more = *r;
      if (!samples.empty()) {
        if (Status s = spool->Add(&samples); !s) return s.error();
        if (record && record->is_open()) {
          wire::SampleBatch batch;
          for (const auto& s : samples) *batch.add_samples() = s;
          if (Status s = record->Append(batch); !s) return s.error();
        }
        result.produced += samples.size();
        uplink.Notify();
      }
      if (!more) {
        log("source finished after " + std::to_string(result.produced) +
            " samples; waiting for the server's acknowledgement");
        uplink.FinishTake();
      }
    }
    // Sleep in the link until the next sample is due.
    const double idle = more ? std::min(source->Idle(), 0.01) : 0.05;
    io.restart();
    if (idle > 0) {
      io.run_for(std::chrono::microseconds(static_cast<int64_t>(idle * 1e6)));
    } else {
      io.poll();
    }
  }
  if (Status s = spool->SaveState(); !s) log(s.error().message);
  result.finished = uplink.done();
  result.refused = uplink.refused();
  result.left_in_spool = spool->pending().size();
  return result;
}

}  // namespace posewatch
