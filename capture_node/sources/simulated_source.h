#pragma once
// `--source simulate:TAKE.bvh`: the five remotes a person wearing them in
// that take would have produced, through the `wiimote` noise model (the same
// sensors posewatch-eval feeds the reconstruction), paced in real time at
// 100 Hz or as fast as the link takes them.

#include <filesystem>
#include <memory>

#include "capture_node/sources/sample_source.h"
#include "common/sensors/virtual_sensors.h"

namespace posewatch {

struct SimulationOptions {
  std::filesystem::path take;
  std::filesystem::path skeleton_dir;
  std::string sensor_set = "5";
  double rate = 100;
  NoiseModel noise = NoiseModel::kWiimote;
  uint64_t seed = 1;
  bool fast = false;
};

Result<std::unique_ptr<SampleSource>> CreateSimulatedSource(const SimulationOptions& options);

}  // namespace posewatch
