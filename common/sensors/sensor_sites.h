#pragma once
// Where a sensor can be worn, and the sensor sets of the evaluation protocol.

#include <array>
#include <string_view>
#include <vector>

#include "common/util/result.h"

namespace posewatch {

enum class SensorSite : int {
  kLeftWrist,
  kRightWrist,
  kLeftAnkle,
  kRightAnkle,
  kChest,
  kLeftClavicle,
  kRightClavicle,
  kLeftHip,
  kRightHip,
  kLeftForearm,
  kRightForearm,
};
inline constexpr int kSensorSiteCount = 11;

std::string_view SiteName(SensorSite site);  // "left_wrist", ...
Result<SensorSite> ParseSiteName(std::string_view name);

// A sensor set: the sites worn, in a fixed order (the order of features).
struct SensorSet {
  std::string_view name;  // "2", "4", "5", "6u", "6l", "8", "10"
  std::vector<SensorSite> sites;
  // In set 5 the chest remote gives the root orientation (thesis 3.3).
  bool chest_orientation = false;
};

Result<SensorSet> ParseSensorSet(std::string_view name);
std::vector<std::string_view> SensorSetNames();

}  // namespace posewatch
