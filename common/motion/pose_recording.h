#pragma once
// Poses (root in metres, local joint rotations) collected into a take of a
// skeleton and written as BVH: what posewatch-eval --out, the server's
// session recordings and the viewer's --record write.

#include <filesystem>
#include <span>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "common/skeleton/skeleton.h"
#include "common/util/result.h"

namespace posewatch {

// A pose as the BVH channel values of a skeleton, the root from metres into
// the skeleton's unit. Allocates nothing after it is made.
class PoseChannels {
 public:
  PoseChannels(Skeleton skeleton, double metres_per_unit);
  std::span<const double> operator()(const glm::dvec3& root_metres,
                                     std::span<const glm::dquat> rotations);

 private:
  Skeleton skeleton_;
  double metres_per_unit_;
  std::vector<glm::dvec3> translations_;
  std::vector<double> values_;
};

class PoseRecording {
 public:
  PoseRecording(Skeleton skeleton, double metres_per_unit, double frame_time);

  void Append(const glm::dvec3& root_metres, std::span<const glm::dquat> rotations);
  int frames() const { return take_.frame_count; }
  const Take& take() const { return take_; }
  // Atomically (a crash leaves the previous file, never half of one).
  Status Write(const std::filesystem::path& path) const;

 private:
  Take take_;
  PoseChannels channels_;
};

}  // namespace posewatch
