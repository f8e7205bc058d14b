#include "common/motion/pose_recording.h"

#include "common/bvh/bvh_writer.h"
#include "common/motion/pose_track.h"

namespace posewatch {

PoseRecording::PoseRecording(Skeleton skeleton, double metres_per_unit, double frame_time)
    : metres_per_unit_(metres_per_unit) {
  take_.skeleton = std::move(skeleton);
  take_.frame_time = frame_time;
  for (const Joint& j : take_.skeleton.joints) translations_.push_back(j.offset);
}

void PoseRecording::Append(const glm::dvec3& root_metres, std::span<const glm::dquat> rotations) {
  const size_t channels = static_cast<size_t>(take_.skeleton.channel_count);
  take_.values.resize(take_.values.size() + channels);
  translations_[0] = root_metres / metres_per_unit_;
  ++take_.frame_count;
  ToChannels(take_.skeleton, rotations, translations_, take_.Frame(take_.frame_count - 1));
}

Status PoseRecording::Write(const std::filesystem::path& path) const {
  return WriteBvhFile(path, take_);
}

}  // namespace posewatch
