#pragma once
// Where a sensor can be worn, and the sensor sets of the evaluation protocol.

#include <array>
#include <string>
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
  kWaist,  // a belt-worn remote on the pelvis
};
inline constexpr int kSensorSiteCount = 12;

std::string_view SiteName(SensorSite site);  // "left_wrist", ...
Result<SensorSite> ParseSiteName(std::string_view name);

// A sensor set: the sites worn, in a fixed order (the order of features).
struct SensorSet {
  std::string name;  // "2", "4", "5", "6u", "6l", "8", "10"
  std::vector<SensorSite> sites;
  // In set 5 the chest remote gives the root orientation (thesis 3.3).
  bool chest_orientation = false;
};

// NAME is one of SensorSetNames(), a site, or sites joined by '+' ("chest+left_ankle").
Result<SensorSet> ParseSensorSet(std::string_view name);
std::vector<std::string_view> SensorSetNames();

// The set of exactly SITES (any order, each once): the named set with those
// sites if there is one, else one named by its sites joined by '+' in site
// order, its chest (when worn) giving the root orientation.
SensorSet SensorSetForSites(std::vector<SensorSite> sites);

}  // namespace posewatch
