#pragma once
// A joint hierarchy as BVH describes it, and one take of motion over it.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

namespace posewatch {

enum class Channel : uint8_t {
  kXposition,
  kYposition,
  kZposition,
  kXrotation,
  kYrotation,
  kZrotation
};

std::string_view ChannelName(Channel c);
std::optional<Channel> ChannelFromName(std::string_view name);  // "Xrotation" ...
bool IsRotation(Channel c);
int ChannelAxis(Channel c);  // 0 = x, 1 = y, 2 = z

struct Joint {
  std::string name;  // End Sites are named "<parent>_End"
  int parent = -1;   // parents always come before their children
  glm::dvec3 offset{0.0};
  std::vector<Channel> channels;  // in file order; empty for End Sites
  int first_channel = 0;          // index of channels[0] within a frame
  bool is_end_site = false;
};

struct Skeleton {
  std::vector<Joint> joints;
  int channel_count = 0;

  int Find(std::string_view name) const;  // -1 when absent
  // Same joints, parents and channel layout (offsets may differ: other actors).
  bool SameHierarchy(const Skeleton& other) const;
  std::string JointList() const;  // comma-separated names, for error messages
};

// One BVH file: a skeleton and its channel values, frame after frame.
struct Take {
  Skeleton skeleton;
  double frame_time = 0.0;  // seconds
  int frame_count = 0;
  std::vector<double> values;  // frame_count * skeleton.channel_count

  std::span<const double> Frame(int f) const {
    return {values.data() + static_cast<size_t>(f) * skeleton.channel_count,
            static_cast<size_t>(skeleton.channel_count)};
  }
  std::span<double> Frame(int f) {
    return {values.data() + static_cast<size_t>(f) * skeleton.channel_count,
            static_cast<size_t>(skeleton.channel_count)};
  }
};

}  // namespace posewatch
