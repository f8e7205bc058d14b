#pragma once
// liblo's arguments point into the message, 4-byte aligned, while lo_arg is
// a union with 8-byte members: read them by copy, not by member access
// (which UndefinedBehaviorSanitizer rightly flags).

#include <lo/lo.h>

#include <cstdint>
#include <cstring>

namespace posewatch::testing {

inline float OscFloat(const lo_arg* a) {
  float f;
  std::memcpy(&f, a, sizeof f);
  return f;
}
inline int32_t OscInt(const lo_arg* a) {
  int32_t i;
  std::memcpy(&i, a, sizeof i);
  return i;
}
inline const char* OscString(const lo_arg* a) {
  return reinterpret_cast<const char*>(a);
}

}  // namespace posewatch::testing
