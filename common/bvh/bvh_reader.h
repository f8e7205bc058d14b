#pragma once
// Reads any BVH: ROOT / JOINT / End Site, any channel count and order per
// joint (per-joint position channels included), tabs or spaces, CRLF,
// exponents. Errors name the file and the line.

#include <filesystem>
#include <string_view>

#include "common/skeleton/skeleton.h"
#include "common/util/result.h"

namespace posewatch {

// SOURCE_NAME is used in error messages only.
Result<Take> ParseBvh(std::string_view text, std::string_view source_name);
Result<Take> ReadBvhFile(const std::filesystem::path& path);

}  // namespace posewatch
