#pragma once
// Forward kinematics along one chain of joints, templated so Ceres can
// differentiate it (jets). Positions are relative to the root, in the
// root's heading frame, in metres: the frame of the database's joint
// positions, velocities and accelerations.

#include <vector>

#include <ceres/rotation.h>
#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace posewatch {

struct ChainLink {
  int joint = -1;
  const glm::dquat* rest = nullptr;  // the local rotation before refinement (updated per frame)
  glm::dvec3 offset{0.0};            // where the next link (or the end) sits in this frame, m
  int param = -1;  // index of the link's rotation-vector block within its term, -1 fixed
};

using Chain = std::vector<ChainLink>;

// The chain with its links' params renumbered into BLOCKS: the blocks of
// the joints that JOINT_BLOCKS (by joint index) marks as optimised, each
// listed once. Chains of one term share BLOCKS.
Chain BindChain(const Chain& chain, const std::vector<double*>& joint_blocks,
                std::vector<double*>* blocks);

// Global rotation (w, x, y, z) and position of the chain's end: each link
// turns by rest * Exp(its parameter block).
template <typename T>
void ChainEnd(const Chain& chain, T const* const* params, T* rotation, T* position) {
  T r[4] = {T(1), T(0), T(0), T(0)};
  T p[3] = {T(0), T(0), T(0)};
  for (const ChainLink& link : chain) {
    const glm::dquat& rest = *link.rest;
    T q[4] = {T(rest.w), T(rest.x), T(rest.y), T(rest.z)};
    if (link.param >= 0) {
      T d[4], qd[4];
      ceres::AngleAxisToQuaternion(params[link.param], d);
      ceres::QuaternionProduct(q, d, qd);
      for (int k = 0; k < 4; ++k) q[k] = qd[k];
    }
    T rn[4];
    ceres::QuaternionProduct(r, q, rn);
    for (int k = 0; k < 4; ++k) r[k] = rn[k];
    const T offset[3] = {T(link.offset.x), T(link.offset.y), T(link.offset.z)};
    T moved[3];
    ceres::UnitQuaternionRotatePoint(r, offset, moved);
    for (int k = 0; k < 3; ++k) p[k] += moved[k];
  }
  for (int k = 0; k < 4; ++k) rotation[k] = r[k];
  for (int k = 0; k < 3; ++k) position[k] = p[k];
}

}  // namespace posewatch
