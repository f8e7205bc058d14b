#pragma once
// Builds a MotionDatabase from BVH files: loads every *.bvh under the folders
// (recursively, in parallel), checks they share one skeleton, labels them and
// preprocesses them (thesis chapter 3), then builds the search index.

#include <filesystem>
#include <vector>

#include "common/skeleton/skeleton_mapping.h"
#include "server/database/motion_database.h"

namespace posewatch {

struct BuildTimings {
  double load_s = 0;        // reading and parsing BVH
  double preprocess_s = 0;  // resampling, kinematics, sensors, features
  double index_s = 0;       // kd-tree
};

// Every *.bvh under FOLDERS (files named directly are taken as they are), sorted.
Result<std::vector<std::filesystem::path>> ListBvhFiles(
    const std::vector<std::filesystem::path>& folders);

Result<MotionDatabase> BuildDatabase(const std::vector<std::filesystem::path>& folders,
                                     const DatabaseParams& params,
                                     const std::vector<SkeletonMapping>& mappings,
                                     BuildTimings* timings = nullptr);

// Builds the search index of an already preprocessed database, and the clip index.
Status BuildIndex(MotionDatabase* db);
// The clip index alone (a few milliseconds: rebuilt rather than cached).
Status BuildClipIndex(MotionDatabase* db);
// Fills DB's mean_pose, mean_height, t_pose and t_pose_error.
void ComputeMeanPoseAndTPose(MotionDatabase* db);

}  // namespace posewatch
