#include "viewer/view/body_shape.h"

#include <algorithm>

#include <glm/geometric.hpp>

#include "common/skeleton/forward_kinematics.h"

namespace posewatch {
namespace {

// The major bones, each with the radius (m) of the bone that ends at it: a
// slim adult's proportions, enough to read as a person from across a room.
struct Major {
  const char* bone;
  float radius;
};
constexpr Major kMajor[] = {
    {"Hips", 0.11f},           {"Spine", 0.12f},          {"Chest", 0.13f},
    {"UpperChest", 0.13f},     {"Neck", 0.06f},           {"Head", 0.05f},
    {"LeftShoulder", 0.05f},   {"LeftUpperArm", 0.05f},   {"LeftLowerArm", 0.045f},
    {"LeftHand", 0.04f},       {"RightShoulder", 0.05f},  {"RightUpperArm", 0.05f},
    {"RightLowerArm", 0.045f}, {"RightHand", 0.04f},      {"LeftUpperLeg", 0.08f},
    {"LeftLowerLeg", 0.075f},  {"LeftFoot", 0.055f},      {"LeftToes", 0.045f},
    {"RightUpperLeg", 0.08f},  {"RightLowerLeg", 0.075f}, {"RightFoot", 0.055f},
    {"RightToes", 0.045f},
};
constexpr float kHeadRadius = 0.1f, kHeadLength = 0.12f;  // head joint to the crown's centre
constexpr float kJointRadius = 0.035f;                    // a rig without humanoid names

}  // namespace

BodyShape::BodyShape(const Skeleton& skeleton, double metres_per_unit,
                     const std::vector<std::string>& humanoid)
    : skeleton_(skeleton) {
  const size_t n = skeleton.joints.size();
  for (const Joint& j : skeleton.joints) translations_.push_back(j.offset * metres_per_unit);
  positions_.resize(n);
  rotations_.resize(n);
  std::vector<float> radius(n, 0);
  for (size_t j = 0; j < n && j < humanoid.size(); ++j) {
    for (const Major& m : kMajor) {
      if (humanoid[j] != m.bone) continue;
      radius[j] = m.radius;
      if (humanoid[j] == "Head") head_ = static_cast<int>(j);
      if (humanoid[j] == "Neck") neck_ = static_cast<int>(j);
    }
  }
  const bool major = std::any_of(radius.begin(), radius.end(), [](float r) { return r > 0; });
  std::vector<int> part_of(n, -1);
  for (size_t j = 0; j < n; ++j) {
    if (major && radius[j] == 0) continue;
    int parent = skeleton.joints[j].parent;
    while (parent >= 0 && part_of[parent] < 0) parent = skeleton.joints[parent].parent;
    part_of[j] = static_cast<int>(parts_.size());
    parts_.push_back(
        {static_cast<int>(j), parent < 0 ? -1 : part_of[parent], major ? radius[j] : kJointRadius});
  }
  if (head_ >= 0 && neck_ >= 0) parts_.push_back({-1, part_of[head_], kHeadRadius});
}

void BodyShape::Pose(const glm::dvec3& root, std::span<const glm::dquat> local, BodyPose* body) {
  if (translations_.empty()) return;
  translations_[0] = root;
  ForwardKinematicsJob job{&skeleton_, local, translations_, positions_, rotations_};
  if (!job.Run()) return;
  body->joints.resize(parts_.size());
  body->parents.resize(parts_.size());
  body->radii.resize(parts_.size());
  for (size_t i = 0; i < parts_.size(); ++i) {
    const Part& p = parts_[i];
    glm::dvec3 at;
    if (p.joint >= 0) {
      at = positions_[p.joint];
    } else {
      // The crown, on from the head along the neck.
      const glm::dvec3 up = positions_[head_] - positions_[neck_];
      const double length = glm::length(up);
      at = positions_[head_] +
           (length > 1e-6 ? up / length : glm::dvec3(0, 1, 0)) * double(kHeadLength);
    }
    body->joints[i] = glm::vec3(at);
    body->parents[i] = p.parent;
    body->radii[i] = p.radius;
  }
}

}  // namespace posewatch
