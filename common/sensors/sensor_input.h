#pragma once
// One sample of the remotes a person wears, as the server's surveillance
// and reconstruction take it: the readings of every site, and which sites
// sent this time.

#include <bitset>

#include "common/sensors/virtual_sensors.h"

namespace posewatch {

using SiteMask = std::bitset<kSensorSiteCount>;

struct SensorInput {
  double time = 0;  // seconds
  SensorFrame readings;
  SiteMask present;  // sites that sent this sample
};

}  // namespace posewatch
