#pragma once
// A pose as VMC (the Virtual Motion Capture protocol of avatar tools) wants
// it: Unity humanoid bones, each relative to the nearest humanoid bone above
// it in the rig (so twist and helper joints in between are folded in), in
// Unity's frame: left-handed, Y up, metres. The topmost humanoid bone (Hips)
// carries the body's place in the room, its position over the floor, and
// /VMC/Ext/Root/Pos stays at the origin. Avatar tools take a bone's rotation
// from its T-pose, with the bone's frame the room's (as VRM's normalised
// bones): each rotation is sent from the rig's own T-pose, which the server
// sends with the skeleton (common/skeleton/t_pose.h), whatever the rig's
// rest is. Made once per skeleton; Compute allocates nothing.

#include <span>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "common/util/result.h"
#include "proto/wire_convert.h"

namespace posewatch {

struct VmcBone {
  std::string name;    // Unity HumanBodyBones
  glm::vec3 position;  // Unity frame, metres, in the parent bone's frame
  glm::quat rotation;  // Unity frame, local to the parent bone
};

// Right-handed Y-up to Unity's left-handed Y-up: x mirrored.
glm::dvec3 ToUnity(const glm::dvec3& p);
glm::dquat ToUnity(const glm::dquat& q);

class VmcPose {
 public:
  // An error when SKELETON names no humanoid bones, or not Hips, or comes
  // without a T-pose.
  static Result<VmcPose> Create(const SkeletonInfo& skeleton);

  // ROOT (metres, over the floor) and the local ROTATIONS of every joint.
  // The bones, in the skeleton's joint order; empty if the pose does not fit.
  const std::vector<VmcBone>& Compute(const glm::dvec3& root,
                                      std::span<const glm::dquat> rotations);

  // JOINT's rotation in the room when the rig stands in its T-pose facing +z.
  const glm::dquat& t_pose(int joint) const { return t_pose_[joint]; }

 private:
  Skeleton skeleton_;
  std::vector<int> joints_;          // per bone: its joint
  std::vector<int> parents_;         // per bone: its parent bone's joint, -1 for the top
  std::vector<glm::dvec3> offsets_;  // per joint: metres (the root's is the pose's)
  std::vector<glm::dquat> t_pose_;   // per joint
  std::vector<glm::dvec3> positions_;
  std::vector<glm::dquat> globals_;
  std::vector<VmcBone> bones_;
};

}  // namespace posewatch
