#pragma once
// The preprocessed motion-capture database (thesis chapter 3): every take
// resampled to one rate, redundant frames dropped, cut into clips, with what
// the reconstruction needs per frame and the search features of one sensor
// set and feature set, indexed by a kd-tree.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "common/skeleton/skeleton.h"
#include "common/skeleton/skeleton_mapping.h"
#include "server/features/features.h"
#include "server/search/feature_index.h"
#include "server/search/pca_projection.h"

namespace posewatch {

struct DatabaseParams {
  double rate = 30.0;                   // database frames per second
  double redundant_threshold_cm = 0.3;  // thesis 3.1
  int clip_length = 12;                 // frames per clip (thesis: 10-15)
  std::string sensors = "5";
  FeatureSet features = FeatureSet::kAcc;
  int feature_window = 4;  // M
  int search_dims = 24;    // principal components searched (0: the raw features)
  IndexParams index;

  // Everything that changes the built database, for cache validation
  // (index.checks is a search setting and may change freely).
  std::string Key() const;
};

struct DatabaseTake {
  std::string file;         // as found under the database folders
  std::string description;  // where the label came from
  std::string label;
  int first_frame = 0;  // into the database's frame arrays
  int frame_count = 0;  // kept frames
  int source_frames = 0;
  int dropped_frames = 0;  // glitched frames cut off (see PrepareTake)
  double source_rate = 0.0;
  double ground_height = 0.0;  // metres along up, estimated from the feet
};

// Per-frame arrays are frame-major; sizes are given by the *_per_frame counts.
struct MotionDatabase {
  Skeleton skeleton;  // the hierarchy every take shares (offsets of the first take)
  SkeletonMapping mapping;
  JointMap joints;
  DatabaseParams params;
  std::vector<DatabaseTake> takes;

  int frame_count = 0;
  std::vector<int32_t> frame_take;     // which take
  std::vector<float> frame_time;       // seconds since the take's start
  std::vector<float> root_position;    // 3: world, metres
  std::vector<float> root_rotation;    // 4 (w, x, y, z): global
  std::vector<float> root_heading;     // 4: the rotation about up that the body faces by
  std::vector<float> root_velocity;    // 3: heading frame, m/s
  std::vector<float> root_height;      // 1: above the take's ground, metres
  std::vector<float> local_rotations;  // 4 per joint (w, x, y, z)
  // Evaluation joints in the root's heading frame (origin at the root,
  // rotated so the person faces +forward), metres, and their derivatives.
  std::vector<float> joint_positions;      // 3 per evaluation joint
  std::vector<float> joint_velocities;     // 3 per evaluation joint, m/s
  std::vector<float> joint_accelerations;  // 3 per evaluation joint, m/s^2
  std::vector<float> site_velocities;      // 3 per sensor site: the remote's point, m/s
  std::vector<float> sensors;              // 10 per site: accel 3, gyro 3, orientation 4

  // Clips of params.clip_length consecutive kept frames of one take.
  std::vector<int32_t> clip_start;  // first frame of each clip

  // Search: features (layout) projected on their principal components
  // (projection), one row per indexed frame.
  FeatureLayout layout;
  PcaProjection projection;
  std::vector<int32_t> indexed_frames;  // row -> frame
  std::vector<float> features;          // rows x search_dim()
  FeatureIndex index;
  // The thesis' clip search: the same features of the clips' first frames.
  std::vector<float> clip_features;  // clips x search_dim()
  FeatureIndex clip_index;
  std::vector<int32_t> row_of_frame;  // frame -> feature row, -1 when not indexed
  // Made when the database is built or loaded (not kept in the cache): every
  // joint's local rotation averaged over the frames (the root's relative to
  // its heading), and the root's mean height. Every reconstruction starts
  // from them; made once, not once per patient.
  std::vector<glm::dquat> mean_pose;
  double mean_height = 0;
  // The rig's T-pose, made from the mean pose, for avatar tools (VMC); empty,
  // with the reason, when the rig cannot have one.
  std::vector<glm::dquat> t_pose;
  std::string t_pose_error;

  int joint_count() const { return static_cast<int>(skeleton.joints.size()); }
  int search_dim() const { return projection.output_dim; }
  int evaluation_joint_count() const { return static_cast<int>(joints.evaluation_joints.size()); }
  size_t MemoryBytes() const;

  // Per-frame values as GLM types.
  glm::dquat Quat(const std::vector<float>& v, size_t i) const {
    return glm::dquat(v[4 * i], v[4 * i + 1], v[4 * i + 2], v[4 * i + 3]);
  }
  glm::dvec3 Vec(const std::vector<float>& v, size_t i) const {
    return glm::dvec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  }
  glm::dquat LocalRotation(int frame, int joint) const {
    return Quat(local_rotations, static_cast<size_t>(frame) * joint_count() + joint);
  }
  glm::dvec3 JointPosition(int frame, int e) const {
    return Vec(joint_positions, static_cast<size_t>(frame) * evaluation_joint_count() + e);
  }
  glm::dvec3 SiteVelocity(int frame, SensorSite site) const {
    return Vec(site_velocities,
               static_cast<size_t>(frame) * kSensorSiteCount + static_cast<int>(site));
  }
  const float* FeatureRow(int frame) const {
    const int32_t row = row_of_frame[frame];
    return row < 0 ? nullptr : features.data() + static_cast<size_t>(row) * search_dim();
  }
  const float* Sensor(int frame, SensorSite site) const {
    return &sensors[(static_cast<size_t>(frame) * kSensorSiteCount + static_cast<int>(site)) * 10];
  }
};

inline constexpr int kSensorFloats = 10;

}  // namespace posewatch
