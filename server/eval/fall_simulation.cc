#include "server/eval/fall_simulation.h"

#include <algorithm>
#include <cmath>

namespace posewatch {

PoseTrack SimulateFall(const PoseTrack& track, const FallSpec& spec, const glm::dvec3& up,
                       double ground) {
  const int start =
      std::clamp(static_cast<int>(spec.start * track.frame_rate), 0, track.frame_count - 1);
  const int fall_frames =
      std::max(1, static_cast<int>(std::lround(spec.duration * track.frame_rate)));
  const int lie_frames = static_cast<int>(spec.lie * track.frame_rate);
  const size_t j = static_cast<size_t>(track.joint_count);
  PoseTrack out = track;
  out.frame_count = start + 1 + fall_frames + lie_frames;
  out.rotations.resize(out.frame_count * j);
  out.translations.resize(out.frame_count * j);

  const glm::dvec3 horizontal = glm::normalize(spec.direction - glm::dot(spec.direction, up) * up);
  const glm::dvec3 axis = glm::normalize(glm::cross(up, horizontal));
  const glm::dvec3 root = track.translations[start * j];
  const glm::dvec3 pivot = root - (glm::dot(root, up) - ground) * up;
  for (int k = 1; k <= fall_frames + lie_frames; ++k) {
    const int f = start + k;
    // theta = final * (t / T)^2 : a body falling from rest, stopped by the floor.
    const double u = std::min(1.0, static_cast<double>(k) / fall_frames);
    const glm::dquat tilt = glm::angleAxis(spec.final_tilt * u * u, axis);
    for (size_t i = 0; i < j; ++i) {
      out.rotations[f * j + i] = track.rotations[start * j + i];
      out.translations[f * j + i] = track.translations[start * j + i];
    }
    out.rotations[f * j] = tilt * track.rotations[start * j];
    out.translations[f * j] = pivot + tilt * (root - pivot);
  }
  return out;
}

}  // namespace posewatch
