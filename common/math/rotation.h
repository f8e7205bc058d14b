#pragma once
// Rotation helpers on GLM (double precision) used by the BVH, kinematics and
// sensor code. Quaternions are unit, Hamilton convention, as GLM's.

#include <span>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "common/skeleton/skeleton.h"

namespace posewatch {

// Product of the rotation channels in file order (BVH convention: "Zrotation
// Xrotation Yrotation" means Rz * Rx * Ry), angles in degrees.
glm::dquat RotationFromChannels(std::span<const Channel> channels, std::span<const double> values);

// Inverse of RotationFromChannels for a joint's channel layout: writes the
// angles (degrees) of q into the rotation slots of VALUES.
void ChannelsFromRotation(std::span<const Channel> channels, const glm::dquat& q,
                          std::span<double> values);

// Rotation vector (axis * angle, radians) of a unit quaternion; the shorter way round.
glm::dvec3 LogMap(const glm::dquat& q);
glm::dquat ExpMap(const glm::dvec3& rotation_vector);

// The rotation about unit AXIS closest to Q (the twist of a swing-twist
// split), and its angle in (-pi, pi].
glm::dquat Twist(const glm::dquat& q, const glm::dvec3& axis);
double TwistAngle(const glm::dquat& q, const glm::dvec3& axis);

// Angle in radians between two rotations.
double AngleBetween(const glm::dquat& a, const glm::dquat& b);

// Rotation about UP that turns horizontal direction FROM onto TO (both are
// projected on the plane orthogonal to UP first).
glm::dquat HeadingRotation(const glm::dvec3& from, const glm::dvec3& to, const glm::dvec3& up);

}  // namespace posewatch
