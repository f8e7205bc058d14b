#include "common/util/utc_time.h"

namespace posewatch {

std::string FormatUtc(std::time_t seconds, const char* format) {
  std::tm tm{};
  if (gmtime_r(&seconds, &tm) == nullptr) return "?";
  char buf[64];
  const size_t n = std::strftime(buf, sizeof(buf), format, &tm);
  return n > 0 ? std::string(buf, n) : "?";
}

}  // namespace posewatch
