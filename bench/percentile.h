#pragma once
// The benchmarks' percentile: the value of V at the rounded position Q (0..1) of the sorted list.

#include <algorithm>
#include <vector>

namespace posewatch {

inline double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

}  // namespace posewatch
