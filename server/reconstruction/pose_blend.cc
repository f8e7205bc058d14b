#include "server/reconstruction/pose_blend.h"

#include <algorithm>

#include "common/math/rotation.h"

namespace posewatch {

void SimilarityWeights(std::span<const double> distances, int best, double best_weight,
                       std::span<double> weights) {
  const size_t n = distances.size();
  if (n == 1) {
    weights[0] = 1.0;
    return;
  }
  constexpr double kFloor = 1e-6;  // identical candidates share equally, not infinitely
  double eta = 0;
  for (size_t i = 0; i < n; ++i) {
    if (static_cast<int>(i) == best) continue;
    const double d = std::max(distances[i], kFloor);
    eta += 1.0 / (4.0 * d * d);
  }
  for (size_t i = 0; i < n; ++i) {
    if (static_cast<int>(i) == best) {
      weights[i] = best_weight;
      continue;
    }
    const double d = std::max(distances[i], kFloor);
    weights[i] = (1.0 - best_weight) * (1.0 / (4.0 * d * d)) / eta;
  }
}

glm::dquat BlendRotation(std::span<const glm::dquat> rotations, std::span<const double> weights) {
  glm::dquat sum(0, 0, 0, 0);
  for (size_t i = 0; i < rotations.size(); ++i) {
    const glm::dquat& q = rotations[i];
    sum += (glm::dot(q, rotations[0]) < 0 ? -q : q) * weights[i];
  }
  const double len = glm::length(sum);
  return len > 1e-12 ? sum / len : rotations[0];
}

glm::dquat CarryOn(const glm::dquat& previous, const glm::dvec3& step, const glm::dquat& blend,
                   double gain, double full_gap) {
  const glm::dquat carried = previous * ExpMap(step);
  if (full_gap > 0) gain *= std::clamp(AngleBetween(carried, blend) / full_gap, kSmallGapGain, 1.0);
  return glm::normalize(glm::slerp(carried, blend, gain));
}

void BlendRotations(std::span<const std::span<const glm::dquat>> poses,
                    std::span<const double> weights, std::span<glm::dquat> out) {
  for (size_t j = 0; j < out.size(); ++j) {
    glm::dquat sum(0, 0, 0, 0);
    const glm::dquat& ref = poses[0][j];
    for (size_t i = 0; i < poses.size(); ++i) {
      const glm::dquat& q = poses[i][j];
      sum += (glm::dot(q, ref) < 0 ? -q : q) * weights[i];
    }
    const double len = glm::length(sum);
    out[j] = len > 1e-12 ? sum / len : ref;
  }
}

}  // namespace posewatch
