#pragma once
// A chain of joints from the root, as the energy terms see it (their
// forward pass and Jacobians: energy_terms.cc). Positions are relative to
// the root, in the root's heading frame, in metres: the frame of the
// database's joint positions, velocities and accelerations.

#include <vector>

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

}  // namespace posewatch
