#pragma once
// `--source replay:LOG`: a capture log this node recorded (--record), sent
// again with its original timing (or --fast) and fresh host timestamps.

#include <filesystem>
#include <memory>

#include "capture_node/sources/sample_source.h"

namespace posewatch {

Result<std::unique_ptr<SampleSource>> CreateReplaySource(const std::filesystem::path& log,
                                                         bool fast);

}  // namespace posewatch
