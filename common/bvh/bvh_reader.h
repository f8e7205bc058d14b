#pragma once
// Reads any BVH: ROOT / JOINT / End Site, any channel count and order per
// joint (per-joint position channels included), tabs or spaces, CRLF,
// exponents. Errors name the file and the line.

#include <filesystem>
#include <span>
#include <string_view>

#include "common/skeleton/skeleton.h"
#include "common/util/result.h"

namespace posewatch {

// SOURCE_NAME is used in error messages only.
Result<Take> ParseBvh(std::string_view text, std::string_view source_name);
Result<Take> ReadBvhFile(const std::filesystem::path& path);

// The hierarchy and the MOTION header of TEXT (which may be only the
// start of a file): the take without its values.
struct BvhHeader {
  Take take;                // skeleton, frame_count, frame_time
  size_t motion_bytes = 0;  // where the first frame line starts
  int motion_line = 0;      // its line number
  int frames_line = 0;      // the line of "Frames:"
};
Result<BvhHeader> ParseBvhHeader(std::string_view text, std::string_view source_name);
// The values of one frame line into OUT (those past its size are counted,
// not kept): how many there are (0: a blank line), or which is no number.
Result<size_t> ParseBvhFrameLine(std::string_view line, std::span<double> out);

}  // namespace posewatch
