#pragma once
// `--source sisfall:PATH`: real recordings of the SisFall dataset (a trial
// file, or a folder of them taken recursively, trial after trial, back to
// back) as one belt-worn remote at the `waist` site, at the stream's rate,
// in real time or as fast as the link takes them (see common/sisfall).

#include <filesystem>
#include <memory>

#include "capture_node/sources/sample_source.h"

namespace posewatch {

// Every trial is read (and checked) before the first sample goes out, so a
// malformed file stops the node at once with FILE:LINE.
Result<std::unique_ptr<SampleSource>> CreateSisfallSource(const std::filesystem::path& path,
                                                          double rate, bool fast);

}  // namespace posewatch
