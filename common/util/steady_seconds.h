#pragma once
// Seconds on the steady clock: for measuring how long work takes, and for
// silences a wall clock step must not fake.

#include <chrono>

namespace posewatch {

inline double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace posewatch
