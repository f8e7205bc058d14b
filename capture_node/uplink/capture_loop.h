#pragma once
// The capture node's main loop: samples from the source go into the spool
// (and the optional --record log) and out through the uplink, until the
// source has ended and the server has acknowledged everything, the server
// refuses the node, or STOP is set. posewatch-capture and the live
// benchmark both run it.

#include <atomic>

#include "capture_node/sources/sample_source.h"
#include "capture_node/uplink/uplink.h"

namespace posewatch {

struct CaptureResult {
  size_t produced = 0;
  bool finished = false;  // everything sent and acknowledged
  std::optional<std::string> refused;
  size_t left_in_spool = 0;
};

Result<CaptureResult> RunCapture(SampleSource* source, Spool* spool, SampleLogWriter* record,
                                 const UplinkOptions& options, const Uplink::Logger& log,
                                 const volatile std::sig_atomic_t* stop);

}  // namespace posewatch
