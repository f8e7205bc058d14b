#include "common/motion/pose_recording.h"

#include "common/bvh/bvh_writer.h"
#include "common/motion/pose_track.h"

namespace posewatch {

PoseChannels::PoseChannels(Skeleton skeleton, double metres_per_unit)
    : skeleton_(std::move(skeleton)),
      metres_per_unit_(metres_per_unit),
      values_(static_cast<size_t>(skeleton_.channel_count)) {
  for (const Joint& j : skeleton_.joints) translations_.push_back(j.offset);
}

std::span<const double> PoseChannels::operator()(const glm::dvec3& root_metres,
                                                 std::span<const glm::dquat> rotations) {
  translations_[0] = root_metres / metres_per_unit_;
  ToChannels(skeleton_, rotations, translations_, values_);
  return values_;
}

PoseRecording::PoseRecording(Skeleton skeleton, double metres_per_unit, double frame_time)
    : channels_(skeleton, metres_per_unit) {
  take_.skeleton = std::move(skeleton);
  take_.frame_time = frame_time;
}

void PoseRecording::Append(const glm::dvec3& root_metres, std::span<const glm::dquat> rotations) {
  const std::span<const double> values = channels_(root_metres, rotations);
  take_.values.insert(take_.values.end(), values.begin(), values.end());
  ++take_.frame_count;
}

Status PoseRecording::Write(const std::filesystem::path& path) const {
  return WriteBvhFile(path, take_);
}

}  // namespace posewatch
