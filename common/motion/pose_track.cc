#include "common/motion/pose_track.h"

#include <algorithm>
#include <cmath>

#include "common/math/rotation.h"

namespace posewatch {

PoseTrack ToPoseTrack(const Take& take) {
  const Skeleton& s = take.skeleton;
  PoseTrack track;
  track.frame_rate = 1.0 / take.frame_time;
  track.joint_count = static_cast<int>(s.joints.size());
  track.frame_count = take.frame_count;
  const size_t n = static_cast<size_t>(track.frame_count) * track.joint_count;
  track.rotations.resize(n);
  track.translations.resize(n);
  for (int f = 0; f < take.frame_count; ++f) {
    const size_t k = static_cast<size_t>(f) * track.joint_count;
    FromChannels(s, take.Frame(f), std::span(track.rotations).subspan(k, track.joint_count),
                 std::span(track.translations).subspan(k, track.joint_count));
  }
  return track;
}

void FromChannels(const Skeleton& skeleton, std::span<const double> values,
                  std::span<glm::dquat> rotations, std::span<glm::dvec3> translations) {
  for (size_t j = 0; j < skeleton.joints.size(); ++j) {
    const Joint& joint = skeleton.joints[j];
    const std::span<const double> in = values.subspan(joint.first_channel, joint.channels.size());
    rotations[j] = RotationFromChannels(joint.channels, in);
    glm::dvec3 t = joint.offset;
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      if (!IsRotation(joint.channels[c])) t[ChannelAxis(joint.channels[c])] = in[c];
    }
    translations[j] = t;
  }
}

void ToChannels(const Skeleton& skeleton, std::span<const glm::dquat> rotations,
                std::span<const glm::dvec3> translations, std::span<double> values) {
  for (size_t j = 0; j < skeleton.joints.size(); ++j) {
    const Joint& joint = skeleton.joints[j];
    const std::span<double> out = values.subspan(joint.first_channel, joint.channels.size());
    ChannelsFromRotation(joint.channels, rotations[j], out);
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      if (!IsRotation(joint.channels[c])) out[c] = translations[j][ChannelAxis(joint.channels[c])];
    }
  }
}

Take ToTake(const Skeleton& skeleton, const PoseTrack& track) {
  Take take;
  take.skeleton = skeleton;
  take.frame_time = 1.0 / track.frame_rate;
  take.frame_count = track.frame_count;
  take.values.resize(static_cast<size_t>(take.frame_count) * skeleton.channel_count);
  for (int f = 0; f < track.frame_count; ++f) {
    ToChannels(skeleton, track.Rotations(f), track.Translations(f), take.Frame(f));
  }
  return take;
}

PoseTrack Resample(const PoseTrack& track, double rate) {
  PoseTrack out;
  out.frame_rate = rate;
  out.joint_count = track.joint_count;
  if (track.frame_count == 0) return out;
  const double duration = (track.frame_count - 1) / track.frame_rate;
  out.frame_count = static_cast<int>(std::floor(duration * rate + 1e-9)) + 1;
  const size_t n = static_cast<size_t>(out.frame_count) * out.joint_count;
  out.rotations.resize(n);
  out.translations.resize(n);
  for (int f = 0; f < out.frame_count; ++f) {
    const double src = f / rate * track.frame_rate;
    const int i0 = std::min(static_cast<int>(std::floor(src)), track.frame_count - 1);
    const int i1 = std::min(i0 + 1, track.frame_count - 1);
    const double alpha = src - i0;
    for (int j = 0; j < track.joint_count; ++j) {
      const size_t a = static_cast<size_t>(i0) * track.joint_count + j;
      const size_t b = static_cast<size_t>(i1) * track.joint_count + j;
      const size_t k = static_cast<size_t>(f) * out.joint_count + j;
      out.rotations[k] = glm::slerp(track.rotations[a], track.rotations[b], alpha);
      out.translations[k] = glm::mix(track.translations[a], track.translations[b], alpha);
    }
  }
  return out;
}

}  // namespace posewatch
