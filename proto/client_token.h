#pragma once
// The token a capture node or viewer presents: the first line of a file
// only its owner may read (--token-file), or $POSEWATCH_TOKEN. Never a
// command-line argument, which every user of the machine sees in `ps`.

#include <filesystem>
#include <string>

#include "common/util/result.h"

namespace posewatch {

inline constexpr char kTokenEnvironment[] = "POSEWATCH_TOKEN";

// FILE if not empty, else the environment; an error says which was wrong.
Result<std::string> ReadClientToken(const std::filesystem::path& file);

}  // namespace posewatch
