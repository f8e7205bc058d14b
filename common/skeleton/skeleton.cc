#include "common/skeleton/skeleton.h"

namespace posewatch {

std::string_view ChannelName(Channel c) {
  switch (c) {
    case Channel::kXposition:
      return "Xposition";
    case Channel::kYposition:
      return "Yposition";
    case Channel::kZposition:
      return "Zposition";
    case Channel::kXrotation:
      return "Xrotation";
    case Channel::kYrotation:
      return "Yrotation";
    case Channel::kZrotation:
      return "Zrotation";
  }
  return "?";
}

std::optional<Channel> ChannelFromName(std::string_view name) {
  for (int c = 0; c < 6; ++c) {
    if (ChannelName(static_cast<Channel>(c)) == name) return static_cast<Channel>(c);
  }
  return std::nullopt;
}

bool IsRotation(Channel c) {
  return c >= Channel::kXrotation;
}

int ChannelAxis(Channel c) {
  return static_cast<int>(c) % 3;
}

int Skeleton::Find(std::string_view name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

bool Skeleton::SameHierarchy(const Skeleton& other) const {
  if (joints.size() != other.joints.size()) return false;
  for (size_t i = 0; i < joints.size(); ++i) {
    const Joint& a = joints[i];
    const Joint& b = other.joints[i];
    if (a.name != b.name || a.parent != b.parent || a.channels != b.channels) return false;
  }
  return true;
}

std::string Skeleton::JointList() const {
  std::string out;
  for (const Joint& j : joints) {
    if (j.is_end_site) continue;
    if (!out.empty()) out += ", ";
    out += j.name;
  }
  return out;
}

}  // namespace posewatch
