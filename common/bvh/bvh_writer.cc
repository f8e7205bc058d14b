#include "common/bvh/bvh_writer.h"

#include <charconv>

#include "common/util/file_io.h"

namespace posewatch {

void AppendBvhNumber(double v, std::string* out) {
  if (v == 0) v = 0;  // no "-0"
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out->append(buf, r.ptr);
}

namespace {

void AppendJoint(const Skeleton& s, int index, int depth, std::string* out) {
  const Joint& j = s.joints[index];
  const std::string indent(depth, '\t');
  if (j.is_end_site) {
    *out += indent + "End Site\n";
  } else {
    *out += indent + (j.parent < 0 ? "ROOT " : "JOINT ") + j.name + "\n";
  }
  *out += indent + "{\n" + indent + "\tOFFSET";
  for (int a = 0; a < 3; ++a) {
    *out += ' ';
    AppendBvhNumber(j.offset[a], out);
  }
  *out += '\n';
  if (!j.is_end_site) {
    *out += indent + "\tCHANNELS " + std::to_string(j.channels.size());
    for (Channel c : j.channels) {
      *out += ' ';
      *out += ChannelName(c);
    }
    *out += '\n';
  }
  for (size_t c = index + 1; c < s.joints.size(); ++c) {
    if (s.joints[c].parent == index) AppendJoint(s, static_cast<int>(c), depth + 1, out);
  }
  *out += indent + "}\n";
}

}  // namespace

std::string FormatBvhHierarchy(const Skeleton& skeleton) {
  std::string out = "HIERARCHY\n";
  if (!skeleton.joints.empty()) AppendJoint(skeleton, 0, 0, &out);
  return out;
}

void AppendBvhFrame(std::span<const double> values, std::string* out) {
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) *out += ' ';
    AppendBvhNumber(values[i], out);
  }
  *out += '\n';
}

std::string FormatBvh(const Take& take) {
  std::string out = FormatBvhHierarchy(take.skeleton);
  out += "MOTION\nFrames: " + std::to_string(take.frame_count) + "\nFrame Time: ";
  AppendBvhNumber(take.frame_time, &out);
  out += '\n';
  for (int f = 0; f < take.frame_count; ++f) AppendBvhFrame(take.Frame(f), &out);
  return out;
}

Status WriteBvhFile(const std::filesystem::path& path, const Take& take) {
  return WriteFileAtomically(path, FormatBvh(take));
}

}  // namespace posewatch
