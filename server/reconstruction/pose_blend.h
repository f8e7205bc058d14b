#pragma once
// Motion-field blending of candidate poses (thesis 5.2).

#include <span>
#include <vector>

#include <glm/gtc/quaternion.hpp>

namespace posewatch {

// Eq. (13): the best candidate (index BEST) weighs BEST_WEIGHT (0.75); the
// others share the rest in proportion to 1 / (4 d^2), d their eq. (12)
// distance to the best. WEIGHTS gets one value per distance; they sum to 1.
void SimilarityWeights(std::span<const double> distances, int best, double best_weight,
                       std::span<double> weights);

// Eq. (14) with rotations blended as rotations: the normalised weighted sum
// of the quaternions, each first put in the same hemisphere as the first.
// OUT[j] blends POSES[i][j] over the candidates i.
void BlendRotations(std::span<const std::span<const glm::dquat>> poses,
                    std::span<const double> weights, std::span<glm::dquat> out);

// The motion-field step of one joint: PREVIOUS turned on by STEP (a
// rotation vector in its local frame: the candidates' own weighted motion
// since their previous frames), then GAIN of the way towards BLEND. A gap
// under FULL_GAP (radians; 0: none) is closed more slowly, in proportion,
// down to kSmallGapGain of GAIN: a small disagreement is the candidates'
// noise, a large one motion the carrying missed.
inline constexpr double kSmallGapGain = 0.2;
glm::dquat CarryOn(const glm::dquat& previous, const glm::dvec3& step, const glm::dquat& blend,
                   double gain, double full_gap = 0);

glm::dquat BlendRotation(std::span<const glm::dquat> rotations, std::span<const double> weights);

}  // namespace posewatch
