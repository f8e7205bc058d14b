#pragma once
// Which joints of a skeleton carry the sensors, count in the evaluation, give
// the heading and touch the ground, and in what unit and up axis the skeleton
// is. One TOML file per skeleton (skeletons/*.toml); code names no joints.

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/sensors/sensor_sites.h"
#include "common/skeleton/skeleton.h"
#include "common/util/result.h"

namespace posewatch {

// Where a remote is strapped: on SEGMENT's bone (it turns with that joint),
// ALONG the way from the joint toward the joint TOWARD as they stand at rest,
// then OFFSET further in the segment's frame, in the file's unit. A remote on
// an ankle rides the shin, not the foot that flexes under it.
struct SitePlacement {
  std::string segment;
  std::string toward;  // empty: ALONG is 0
  double along = 0;
  glm::dvec3 offset{0.0};
  int line = 0;  // in the mapping file, for errors found against a skeleton
};

struct SkeletonMapping {
  std::string name;
  std::filesystem::path file;
  double metres_per_unit = 0.01;
  glm::dvec3 up{0, 1, 0};
  std::string root;
  std::array<SitePlacement, kSensorSiteCount> sites;
  std::string left_hip, right_hip;  // heading
  std::string left_foot, left_toe, right_foot, right_toe;
  std::vector<std::string> evaluation_joints;
  std::vector<std::string> angle_joints;
  // [humanoid], optional: Unity bone name -> joint, for avatar tools (VMC).
  // A joint the skeleton lacks is left out, not a mismatch.
  std::vector<std::pair<std::string, std::string>> humanoid;

  // Every joint the mapping needs, for matching it to a skeleton (the
  // optional [humanoid] joints are not among them).
  std::vector<std::string> NamedJoints() const;
};

// The mapping's joints as indices into one skeleton.
struct JointMap {
  int root = -1;
  std::array<int, kSensorSiteCount> sites{};  // the segment each remote turns with
  // Per site: where on its segment the remote sits, in the segment's frame
  // and the file's unit (see SitePlacement).
  std::array<glm::dvec3, kSensorSiteCount> site_offsets{};
  int left_hip = -1, right_hip = -1;
  int left_foot = -1, left_toe = -1, right_foot = -1, right_toe = -1;
  std::vector<int> evaluation_joints;
  std::vector<int> angle_joints;
  std::vector<std::string> humanoid;  // per joint: its Unity bone name, or empty
};

Result<SkeletonMapping> ParseMapping(std::string_view toml_text, const std::filesystem::path& file);
Result<SkeletonMapping> LoadMapping(const std::filesystem::path& file);
// Every *.toml in DIR, sorted by file name.
Result<std::vector<SkeletonMapping>> LoadMappings(const std::filesystem::path& dir);

// The first mapping whose joints all exist in SKELETON, matched with the root
// joint possibly below the file's root (see Reroot). An error lists the
// skeleton's joints so that a user can write a mapping for it.
Result<const SkeletonMapping*> FindMapping(const std::vector<SkeletonMapping>& mappings,
                                           const Skeleton& skeleton, std::string_view source);

Result<JointMap> ResolveMapping(const SkeletonMapping& mapping, const Skeleton& skeleton);

// Takes whose root sits above the body's root joint (an extra scene root such
// as RL_BoneRoot) get the subtree below ROOT, with the root's global position
// and rotation baked into its channels, so all takes share one hierarchy.
Result<Take> Reroot(const Take& take, std::string_view root);

}  // namespace posewatch
