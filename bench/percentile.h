#pragma once
// The benchmarks' percentile: the nearest-rank value of V at Q (0..1).

#include <algorithm>
#include <vector>

namespace posewatch {

inline double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

}  // namespace posewatch
