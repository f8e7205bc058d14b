#include "common/skeleton/t_pose.h"

#include <optional>
#include <string_view>

#include <glm/gtc/constants.hpp>
#define GLM_ENABLE_EXPERIMENTAL
#include <glm/gtx/quaternion.hpp>

#include "common/skeleton/forward_kinematics.h"

namespace posewatch {

void PoseAverage::Add(std::span<const glm::dquat> pose) {
  if (count_ == 0) sum_.assign(pose.size(), glm::dquat(0, 0, 0, 0));
  if (pose.size() != sum_.size()) return;
  for (size_t j = 0; j < pose.size(); ++j) {
    // q and -q are one rotation.
    sum_[j] += glm::dot(pose[j], sum_[j]) < 0 ? -pose[j] : pose[j];
  }
  ++count_;
}

std::vector<glm::dquat> PoseAverage::Mean() const {
  std::vector<glm::dquat> mean(sum_.size(), glm::dquat(1, 0, 0, 0));
  for (size_t j = 0; j < sum_.size(); ++j) {
    if (glm::length(sum_[j]) > 0) mean[j] = glm::normalize(sum_[j]);
  }
  return mean;
}

namespace {

// Where a limb bone points in the T-pose; none for the bones that keep
// their neutral rotation (the shoulders, feet, toes, fingers, eyes, jaw;
// the trunk, which is only stood upright as a whole).
std::optional<glm::dvec3> TPoseDirection(std::string_view bone) {
  const bool left = bone.starts_with("Left");
  if (!left && !bone.starts_with("Right")) return std::nullopt;
  const std::string_view part = bone.substr(left ? 4 : 5);
  for (std::string_view arm : {"UpperArm", "LowerArm", "Hand"}) {
    if (part == arm) return glm::dvec3(left ? 1 : -1, 0, 0);
  }
  if (part == "UpperLeg" || part == "LowerLeg") return glm::dvec3(0, -1, 0);
  return std::nullopt;
}

}  // namespace

Result<std::vector<glm::dquat>> MakeTPose(const Skeleton& skeleton,
                                          const std::vector<std::string>& humanoid,
                                          std::vector<glm::dquat> neutral, const glm::dvec3& up) {
  if (up != glm::dvec3(0, 1, 0)) return Error{"T-pose: the rig's up axis is not y, as VMC's is"};
  const size_t n = skeleton.joints.size();
  if (neutral.size() != n) return Error{"T-pose: the neutral pose has another joint count"};
  const auto bone = [&](size_t j) {
    return j < humanoid.size() ? std::string_view(humanoid[j]) : std::string_view();
  };
  // Each humanoid bone's humanoid children: a limb bone points toward the
  // one that carries its line on, else its only one, else the mean of all
  // its children in the rig (a hand's fingers).
  std::vector<std::vector<int>> below(n);
  int hips = -1, head = -1;
  for (size_t j = 0; j < n; ++j) {
    if (bone(j).empty()) continue;
    if (bone(j) == "Hips") hips = static_cast<int>(j);
    if (bone(j) == "Head") head = static_cast<int>(j);
    int p = skeleton.joints[j].parent;
    while (p >= 0 && bone(p).empty()) p = skeleton.joints[p].parent;
    if (p >= 0) below[p].push_back(static_cast<int>(j));
  }
  if (hips < 0) return Error{"T-pose: no joint is the humanoid Hips"};
  std::vector<glm::dvec3> offsets(n), positions(n);
  std::vector<glm::dquat> globals(n);
  for (size_t j = 0; j < n; ++j) offsets[j] = skeleton.joints[j].offset;
  offsets[0] = glm::dvec3(0);
  ForwardKinematicsJob fk{&skeleton, neutral, offsets, positions, globals};
  if (!fk.Run()) return Error{"T-pose: the skeleton's joints are not in order"};
  // Turns joint J in the room so that FROM points along unit TO; half a turn
  // about the front when they are opposite, so that its front stays in front.
  const auto turn = [&](int j, const glm::dvec3& from, const glm::dvec3& to) {
    const glm::dvec3 d = glm::normalize(from);
    const glm::dquat swing = glm::dot(d, to) < -0.9999
                                 ? glm::angleAxis(glm::pi<double>(), glm::dvec3(0, 0, 1))
                                 : glm::rotation(d, to);
    const int p = skeleton.joints[j].parent;
    const glm::dquat parent = p < 0 ? glm::dquat(1, 0, 0, 0) : globals[p];
    neutral[j] = glm::normalize(glm::inverse(parent) * swing * globals[j]);
    fk.Run();
  };
  // The trunk stands upright as a whole, the head above the hips; its own
  // curve is the neutral pose's (a rig's spine bones point any way).
  if (head >= 0 && positions[head] != positions[hips]) {
    turn(hips, positions[head] - positions[hips], {0, 1, 0});
  }
  for (size_t j = 0; j < n; ++j) {
    const std::optional<glm::dvec3> direction = TPoseDirection(bone(j));
    if (!direction) continue;
    glm::dvec3 along(0);
    for (int k : below[j]) {
      if (along == glm::dvec3(0) && TPoseDirection(bone(k)) == direction) {
        along = positions[k] - positions[j];
      }
    }
    if (along == glm::dvec3(0) && below[j].size() == 1) {
      along = positions[below[j][0]] - positions[j];
    }
    if (along == glm::dvec3(0)) {
      for (size_t c = j + 1; c < n; ++c) {
        if (skeleton.joints[c].parent == static_cast<int>(j)) along += positions[c] - positions[j];
      }
    }
    // A bone with nothing below it keeps its neutral rotation.
    if (glm::length(along) > 0) turn(static_cast<int>(j), along, *direction);
  }
  return neutral;
}

}  // namespace posewatch
