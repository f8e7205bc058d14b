#include "server/features/features.h"

#include <algorithm>

#include <glm/gtc/quaternion.hpp>

namespace posewatch {

Result<FeatureSet> ParseFeatureSet(std::string_view name) {
  if (name == "acc") return FeatureSet::kAcc;
  if (name == "acc+gyro") return FeatureSet::kAccGyro;
  if (name == "acc+ori") return FeatureSet::kAccOri;
  return Error{"unknown feature set '" + std::string(name) + "' (known: acc, acc+gyro, acc+ori)"};
}

std::string_view FeatureSetName(FeatureSet set) {
  switch (set) {
    case FeatureSet::kAcc:
      return "acc";
    case FeatureSet::kAccGyro:
      return "acc+gyro";
    case FeatureSet::kAccOri:
      return "acc+ori";
  }
  return "?";
}

namespace {

// The orientation reference: the chest when worn, else the set's first site.
SensorSite Reference(const SensorSet& sensors) {
  const auto chest = std::find(sensors.sites.begin(), sensors.sites.end(), SensorSite::kChest);
  return chest != sensors.sites.end() ? *chest : sensors.sites.front();
}

}  // namespace

int FeatureLayout::Dimension() const {
  const int sites = static_cast<int>(sensors.sites.size());
  int dim = sites * 3 * window;
  if (set == FeatureSet::kAccGyro) dim += sites * 3 * window;
  if (set == FeatureSet::kAccOri) dim += (sites - 1) * 6;
  return dim;
}

void ComputeFeature(const FeatureLayout& layout, std::span<const SensorFrame* const> window,
                    std::span<float> out) {
  size_t k = 0;
  for (const SensorFrame* frame : window) {
    for (SensorSite s : layout.sensors.sites) {
      const SensorReading& r = (*frame)[static_cast<int>(s)];
      for (int a = 0; a < 3; ++a) out[k++] = static_cast<float>(r.accel[a]) * layout.accel_scale;
      if (layout.set == FeatureSet::kAccGyro) {
        for (int a = 0; a < 3; ++a) out[k++] = static_cast<float>(r.gyro[a]) * layout.gyro_scale;
      }
    }
  }
  if (layout.set == FeatureSet::kAccOri) {
    const SensorFrame& now = *window.back();
    const SensorSite ref = Reference(layout.sensors);
    const glm::dquat inv_ref = glm::inverse(now[static_cast<int>(ref)].orientation);
    for (SensorSite s : layout.sensors.sites) {
      if (s == ref) continue;
      // Two columns of the relative rotation matrix: continuous, unlike angles.
      const glm::dmat3 m = glm::mat3_cast(inv_ref * now[static_cast<int>(s)].orientation);
      for (int c = 0; c < 2; ++c) {
        for (int a = 0; a < 3; ++a) out[k++] = static_cast<float>(m[c][a]) * layout.orient_scale;
      }
    }
  }
}

void ComputeTrackFeature(const FeatureLayout& layout, const SensorTrack& track, int frame,
                         std::span<float> out) {
  constexpr int kMaxWindow = 64;
  const SensorFrame* window[kMaxWindow];
  const int n = std::min(layout.window, kMaxWindow);
  for (int w = 0; w < n; ++w) window[w] = &track.frames[frame - n + 1 + w];
  ComputeFeature(layout, std::span(window, n), out);
}

}  // namespace posewatch
