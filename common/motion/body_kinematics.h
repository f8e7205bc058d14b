#pragma once
// The body seen from its own root: heading, joint positions in the heading
// frame and their derivatives, root height above the estimated ground. Used
// to preprocess database takes and to score reconstructions alike.

#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "common/skeleton/forward_kinematics.h"
#include "common/skeleton/skeleton_mapping.h"

namespace posewatch {

// The horizontal direction a body faces: perpendicular to the left-hip to
// right-hip line, as the evaluation protocol defines heading.
glm::dvec3 FacingDirection(const glm::dvec3& left_hip, const glm::dvec3& right_hip,
                           const glm::dvec3& up);
// The fixed horizontal axis that heading angles are measured from.
glm::dvec3 ReferenceForward(const glm::dvec3& up);
// Rotation about UP that turns ReferenceForward(up) onto the facing direction.
glm::dquat HeadingOf(const glm::dvec3& left_hip, const glm::dvec3& right_hip, const glm::dvec3& up);

struct BodyKinematics {
  // Per frame, per evaluation joint: heading frame, metres, m/s, m/s^2.
  std::vector<glm::dvec3> positions, velocities, accelerations;
  // Per frame, per sensor site: the velocity of the remote's point, the same way.
  std::vector<glm::dvec3> site_velocities;
  std::vector<glm::dquat> heading;        // per frame
  std::vector<glm::dvec3> root_velocity;  // per frame, heading frame, m/s
  std::vector<double> root_height;        // per frame, metres above ground
  double ground_height = 0;               // metres along up
};

// The ground is estimated from the feet: the 5th percentile over the take of
// the lowest foot or toe joint, so a few frames of noise do not move it.
double EstimateGroundHeight(const GlobalTrack& global, const JointMap& joints,
                            const SkeletonMapping& mapping);

BodyKinematics ComputeBodyKinematics(const GlobalTrack& global, double rate, const JointMap& joints,
                                     const SkeletonMapping& mapping);

}  // namespace posewatch
