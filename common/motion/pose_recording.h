#pragma once
// Poses (root in metres, local joint rotations) collected into a take of a
// skeleton and written as BVH: what posewatch-eval --out, the server's
// session recordings and the viewer's --record write.

#include <filesystem>
#include <span>

#include <glm/gtc/quaternion.hpp>

#include "common/skeleton/skeleton.h"
#include "common/util/result.h"

namespace posewatch {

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
  double metres_per_unit_;
  std::vector<glm::dvec3> translations_;
};

}  // namespace posewatch
