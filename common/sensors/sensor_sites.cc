#include "common/sensors/sensor_sites.h"

#include <algorithm>
#include <string>

namespace posewatch {
namespace {

constexpr std::array<std::string_view, kSensorSiteCount> kSiteNames = {
    "left_wrist",     "right_wrist", "left_ankle", "right_ankle",  "chest",         "left_clavicle",
    "right_clavicle", "left_hip",    "right_hip",  "left_forearm", "right_forearm", "waist"};

using S = SensorSite;
const std::vector<S> kLimbs = {S::kLeftWrist, S::kRightWrist, S::kLeftAnkle, S::kRightAnkle};

std::vector<S> Concat(std::vector<S> a, const std::vector<S>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

}  // namespace

std::string_view SiteName(SensorSite site) {
  return kSiteNames[static_cast<int>(site)];
}

Result<SensorSite> ParseSiteName(std::string_view name) {
  for (int i = 0; i < kSensorSiteCount; ++i) {
    if (kSiteNames[i] == name) return static_cast<SensorSite>(i);
  }
  return Error{"unknown sensor site '" + std::string(name) + "'"};
}

std::vector<std::string_view> SensorSetNames() {
  return {"2", "4", "5", "6u", "6l", "8", "10"};
}

SensorSet SensorSetForSites(std::vector<SensorSite> sites) {
  std::sort(sites.begin(), sites.end());
  for (std::string_view n : SensorSetNames()) {
    SensorSet named = ParseSensorSet(n).value();
    std::vector<SensorSite> sorted = named.sites;
    std::sort(sorted.begin(), sorted.end());
    if (sorted == sites) return named;
  }
  SensorSet out;
  for (SensorSite s : sites) out.name += (out.name.empty() ? "" : "+") + std::string(SiteName(s));
  out.sites = std::move(sites);
  out.chest_orientation =
      std::find(out.sites.begin(), out.sites.end(), S::kChest) != out.sites.end();
  return out;
}

Result<SensorSet> ParseSensorSet(std::string_view name) {
  const std::vector<S> clavicles = {S::kLeftClavicle, S::kRightClavicle};
  const std::vector<S> hips = {S::kLeftHip, S::kRightHip};
  const std::vector<S> forearms = {S::kLeftForearm, S::kRightForearm};
  if (name == "2") return SensorSet{"2", {S::kRightWrist, S::kRightAnkle}};
  if (name == "4") return SensorSet{"4", kLimbs};
  if (name == "5") return SensorSet{"5", Concat(kLimbs, {S::kChest}), true};
  if (name == "6u") return SensorSet{"6u", Concat(kLimbs, clavicles)};
  if (name == "6l") return SensorSet{"6l", Concat(kLimbs, hips)};
  if (name == "8") return SensorSet{"8", Concat(Concat(kLimbs, clavicles), hips)};
  if (name == "10") {
    return SensorSet{"10", Concat(Concat(Concat(kLimbs, clavicles), hips), forearms)};
  }
  if (name.find('+') != std::string_view::npos || ParseSiteName(name)) {
    std::vector<S> sites;
    for (size_t at = 0; at <= name.size();) {
      const size_t plus = std::min(name.find('+', at), name.size());
      Result<S> site = ParseSiteName(name.substr(at, plus - at));
      if (!site) return Error{"sensor set '" + std::string(name) + "': " + site.error().message};
      if (std::find(sites.begin(), sites.end(), *site) != sites.end()) {
        return Error{"sensor set '" + std::string(name) + "': a site twice"};
      }
      sites.push_back(*site);
      at = plus + 1;
    }
    return SensorSetForSites(std::move(sites));
  }
  std::string known;
  for (std::string_view n : SensorSetNames()) known += (known.empty() ? "" : ", ") + std::string(n);
  return Error{"unknown sensor set '" + std::string(name) + "' (known: " + known + ")"};
}

}  // namespace posewatch
