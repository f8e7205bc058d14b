#pragma once
// A take as local joint transforms per frame: what kinematics, resampling and
// blending work on (channel values are only the file encoding).

#include <span>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "common/skeleton/skeleton.h"

namespace posewatch {

struct PoseTrack {
  double frame_rate = 0.0;
  int joint_count = 0;
  int frame_count = 0;
  std::vector<glm::dquat> rotations;     // local, frame-major: [frame * joint_count + joint]
  std::vector<glm::dvec3> translations;  // local: the OFFSET, or the position channels

  std::span<const glm::dquat> Rotations(int f) const {
    return {rotations.data() + static_cast<size_t>(f) * joint_count,
            static_cast<size_t>(joint_count)};
  }
  std::span<const glm::dvec3> Translations(int f) const {
    return {translations.data() + static_cast<size_t>(f) * joint_count,
            static_cast<size_t>(joint_count)};
  }
};

PoseTrack ToPoseTrack(const Take& take);

// One frame's local transforms from its channel values.
void FromChannels(const Skeleton& skeleton, std::span<const double> values,
                  std::span<glm::dquat> rotations, std::span<glm::dvec3> translations);
// Channel values for one frame of local transforms (inverse of FromChannels).
void ToChannels(const Skeleton& skeleton, std::span<const glm::dquat> rotations,
                std::span<const glm::dvec3> translations, std::span<double> values);
Take ToTake(const Skeleton& skeleton, const PoseTrack& track);

// The track at RATE frames per second over the same duration: translations
// interpolated linearly, rotations by slerp.
PoseTrack Resample(const PoseTrack& track, double rate);

}  // namespace posewatch
