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
// The file is created with MODE (before the umask).
Status WriteFileAtomically(const std::filesystem::path& path, std::string_view data,
                           unsigned mode = 0644);
// Forces PATH (a file or a folder) to the disk.
Status SyncFile(const std::filesystem::path& path);

}  // namespace posewatch
