#pragma once
// A BVH take made ready for the pipeline: matched to its skeleton mapping,
// re-rooted at the body's root, cut to its longest stretch without
// discontinuities, resampled and put through forward kinematics. The
// database builder, the evaluation and the simulated capture node all start
// from here, so they all see a take the same way.

#include <filesystem>
#include <string>
#include <vector>

#include "common/motion/pose_track.h"
#include "common/skeleton/forward_kinematics.h"
#include "common/skeleton/skeleton_mapping.h"
#include "common/util/result.h"

namespace posewatch {

// Faster than this, a root is not moving but jumping (a glitched frame).
inline constexpr double kMaxRootSpeed = 12.0;               // m/s
inline constexpr double kMaxRootTurnRate = 6 * 3.14159265;  // rad/s

struct PreparedTake {
  std::string file;
  Take take;  // re-rooted and cut, at the file's own rate
  const SkeletonMapping* mapping = nullptr;
  JointMap joints;
  int first_source_frame = 0;  // the cut's first frame in the file
  int dropped_frames = 0;      // frames outside the cut
  double rate = 0;             // of track and global
  PoseTrack track;
  GlobalTrack global;
};

// The longest run of frames [begin, end) whose root never jumps.
std::pair<int, int> LongestContinuousRun(const Take& take, double metres_per_unit);

Result<PreparedTake> PrepareTake(const std::filesystem::path& file,
                                 const std::vector<SkeletonMapping>& mappings, double rate);
Result<PreparedTake> PrepareTake(const Take& take, const std::string& name,
                                 const std::vector<SkeletonMapping>& mappings, double rate);

}  // namespace posewatch
