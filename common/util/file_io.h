#pragma once
// Whole-file reads and crash-safe writes shared by every program.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "common/util/result.h"

namespace posewatch {

Result<std::string> ReadFile(const std::filesystem::path& path);

// Writes to PATH.tmp, flushes it to disk, then renames it over PATH: a full
// disk or a crash leaves the old file intact, never a half-written one.
Status WriteFileAtomically(const std::filesystem::path& path, std::string_view data);

}  // namespace posewatch
