#include "common/motion/body_kinematics.h"

#include <algorithm>
#include <cmath>

#include "common/math/rotation.h"

namespace posewatch {

glm::dvec3 ReferenceForward(const glm::dvec3& up) {
  return std::abs(up.z) > 0.5 ? glm::dvec3(0, 1, 0) : glm::dvec3(0, 0, 1);
}

glm::dvec3 FacingDirection(const glm::dvec3& left_hip, const glm::dvec3& right_hip,
                           const glm::dvec3& up) {
  glm::dvec3 f = glm::cross(left_hip - right_hip, up);
  f -= glm::dot(f, up) * up;
  const double len = glm::length(f);
  return len > 1e-12 ? f / len : ReferenceForward(up);
}

glm::dquat HeadingOf(const glm::dvec3& left_hip, const glm::dvec3& right_hip,
                     const glm::dvec3& up) {
  return HeadingRotation(ReferenceForward(up), FacingDirection(left_hip, right_hip, up), up);
}

double EstimateGroundHeight(const GlobalTrack& global, const JointMap& joints,
                            const SkeletonMapping& mapping) {
  std::vector<double> lowest(global.frame_count);
  for (int f = 0; f < global.frame_count; ++f) {
    double h = INFINITY;
    for (int j : {joints.left_foot, joints.left_toe, joints.right_foot, joints.right_toe}) {
      h = std::min(h, glm::dot(global.Position(f, j), mapping.up));
    }
    lowest[f] = h * mapping.metres_per_unit;
  }
  if (lowest.empty()) return 0;
  const size_t k = lowest.size() / 20;
  std::nth_element(lowest.begin(), lowest.begin() + k, lowest.end());
  return lowest[k];
}

BodyKinematics ComputeBodyKinematics(const GlobalTrack& global, double rate, const JointMap& joints,
                                     const SkeletonMapping& mapping) {
  BodyKinematics k;
  const int n = global.frame_count;
  const size_t E = joints.evaluation_joints.size();
  const double unit = mapping.metres_per_unit;
  const glm::dvec3& up = mapping.up;
  k.ground_height = EstimateGroundHeight(global, joints, mapping);
  k.positions.resize(n * E);
  k.velocities.resize(n * E);
  k.accelerations.resize(n * E);
  k.site_velocities.resize(n * kSensorSiteCount);
  std::vector<glm::dvec3> site_positions(n * kSensorSiteCount);
  k.heading.resize(n);
  k.root_velocity.resize(n);
  k.root_height.resize(n);
  for (int f = 0; f < n; ++f) {
    k.heading[f] =
        HeadingOf(global.Position(f, joints.left_hip), global.Position(f, joints.right_hip), up);
    const glm::dquat inv = glm::inverse(k.heading[f]);
    const glm::dvec3 root = global.Position(f, joints.root);
    for (size_t e = 0; e < E; ++e) {
      k.positions[f * E + e] =
          inv * (global.Position(f, joints.evaluation_joints[e]) - root) * unit;
    }
    for (int s = 0; s < kSensorSiteCount; ++s) {
      site_positions[f * kSensorSiteCount + s] =
          inv * (global.PointOn(f, joints.sites[s], joints.site_offsets[s]) - root) * unit;
    }
    k.root_height[f] = glm::dot(root, up) * unit - k.ground_height;
  }
  // Central differences inside the take, one-sided at its ends.
  const double dt = 1.0 / rate;
  for (int f = 0; f < n; ++f) {
    const int a = std::max(f - 1, 0);
    const int b = std::min(f + 1, n - 1);
    const int c = std::clamp(f, 1, std::max(n - 2, 1));
    const glm::dquat inv = glm::inverse(k.heading[f]);
    if (b > a) {
      k.root_velocity[f] = inv *
                           (global.Position(b, joints.root) - global.Position(a, joints.root)) *
                           (unit / ((b - a) * dt));
    }
    for (int s = 0; s < kSensorSiteCount && b > a; ++s) {
      k.site_velocities[f * kSensorSiteCount + s] =
          (site_positions[b * kSensorSiteCount + s] - site_positions[a * kSensorSiteCount + s]) /
          ((b - a) * dt);
    }
    for (size_t e = 0; e < E; ++e) {
      if (b > a) {
        k.velocities[f * E + e] =
            (k.positions[b * E + e] - k.positions[a * E + e]) / ((b - a) * dt);
      }
      if (n >= 3) {
        k.accelerations[f * E + e] = (k.positions[(c + 1) * E + e] - 2.0 * k.positions[c * E + e] +
                                      k.positions[(c - 1) * E + e]) /
                                     (dt * dt);
      }
    }
  }
  return k;
}

}  // namespace posewatch
