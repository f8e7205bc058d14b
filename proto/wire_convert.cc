#include "proto/wire_convert.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "common/skeleton/humanoid_bones.h"
#include "common/util/log_text.h"

namespace posewatch {
namespace {

bool Finite(const wire::Vec3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

}  // namespace

void ToWire(const glm::dvec3& v, wire::Vec3* out) {
  out->set_x(static_cast<float>(v.x));
  out->set_y(static_cast<float>(v.y));
  out->set_z(static_cast<float>(v.z));
}

void ToWire(const glm::dquat& q, wire::Quat* out) {
  out->set_w(static_cast<float>(q.w));
  out->set_x(static_cast<float>(q.x));
  out->set_y(static_cast<float>(q.y));
  out->set_z(static_cast<float>(q.z));
}

glm::dvec3 FromWire(const wire::Vec3& v) {
  return {v.x(), v.y(), v.z()};
}
glm::dquat FromWire(const wire::Quat& q) {
  return glm::normalize(glm::dquat(q.w(), q.x(), q.y(), q.z()));
}

int64_t WallClockMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

SensorReading ReadingFromWire(const wire::SensorSample& sample) {
  SensorReading r;
  r.accel = FromWire(sample.accel());
  r.gyro = FromWire(sample.gyro());
  r.orientation = FromWire(sample.orientation());
  return r;
}

SampleHealth HealthFromWire(const wire::SensorSample& sample) {
  return {(sample.flags() & wire::SAMPLE_BATTERY_LOW) != 0,
          (sample.flags() & wire::SAMPLE_GYRO_VALID) == 0};
}

void ReadingToWire(const SensorReading& reading, wire::SensorSample* out) {
  ToWire(reading.accel, out->mutable_accel());
  ToWire(reading.gyro, out->mutable_gyro());
  ToWire(reading.orientation, out->mutable_orientation());
}

Status ValidateSample(const wire::SensorSample& s) {
  const std::string where = "sample (site " + std::to_string(s.site()) + ", sequence " +
                            std::to_string(s.sequence()) + "): ";
  if (s.site() >= static_cast<uint32_t>(kSensorSiteCount)) {
    return Error{where + "site " + std::to_string(s.site()) + " out of range"};
  }
  if (s.sequence() == 0) return Error{where + "sequence must start at 1"};
  auto within = [&](const char* field, const wire::Vec3& v, double limit) -> Status {
    const float c[3] = {v.x(), v.y(), v.z()};
    for (int i = 0; i < 3; ++i) {
      if (!std::isfinite(c[i]) || std::abs(c[i]) > limit) {
        return Error{where + field + "." + "xyz"[i] + " " + std::to_string(c[i]) +
                     " is not finite or beyond +-" + std::to_string(limit)};
      }
    }
    return {};
  };
  if (!s.has_accel()) return Error{where + "accel missing"};
  if (Status st = within("accel", s.accel(), kMaxSampleAccel); !st) return st;
  if (!s.has_gyro()) return Error{where + "gyro missing"};
  if (Status st = within("gyro", s.gyro(), kMaxSampleGyro); !st) return st;
  if (!s.has_orientation()) return Error{where + "orientation missing"};
  const wire::Quat& q = s.orientation();
  const double n = std::sqrt(double(q.w()) * q.w() + double(q.x()) * q.x() + double(q.y()) * q.y() +
                             double(q.z()) * q.z());
  if (!std::isfinite(n) || std::abs(n - 1) > 1e-3) {
    return Error{where + "orientation is not a unit quaternion"};
  }
  for (auto [field, t] : {std::pair{"host_time_us", s.host_time_us()},
                          std::pair{"device_time_us", s.device_time_us()}}) {
    if (t < 0 || t > kMaxTimestampUs) {
      return Error{where + field + " " + std::to_string(t) + " out of range"};
    }
  }
  if (s.battery() > 255) return Error{where + "battery " + std::to_string(s.battery()) + " > 255"};
  if (s.buttons() > 0xFFFF) return Error{where + "buttons has bits beyond 16"};
  constexpr uint32_t kKnownFlags = (wire::SAMPLE_CALIBRATING << 1) - 1;
  if (s.flags() & ~kKnownFlags) return Error{where + "unknown flags"};
  return {};
}

void DescribeSkeleton(const SkeletonInfo& info, wire::SkeletonDescription* out) {
  out->Clear();
  for (size_t i = 0; i < info.skeleton.joints.size(); ++i) {
    const Joint& j = info.skeleton.joints[i];
    wire::SkeletonJoint* w = out->add_joints();
    w->set_name(j.name);
    w->set_parent(j.parent);
    ToWire(j.offset, w->mutable_offset());
    std::string channels;
    for (Channel c : j.channels) {
      if (!channels.empty()) channels += ' ';
      channels += ChannelName(c);
    }
    w->set_channels(channels);
    w->set_end_site(j.is_end_site);
    if (i < info.humanoid.size()) w->set_humanoid(info.humanoid[i]);
    if (i < info.t_pose.size()) {
      const glm::dquat& q = info.t_pose[i];
      for (double v : {q.w, q.x, q.y, q.z}) w->add_t_pose(static_cast<float>(v));
    }
  }
  out->set_metres_per_unit(info.metres_per_unit);
  out->set_frame_rate(info.frame_rate);
  for (const std::string& l : info.action_labels) out->add_action_labels(l);
  out->set_filter_latency_frames(info.filter_latency_frames);
  out->set_name(info.name);
}

Result<SkeletonInfo> SkeletonFromWire(const wire::SkeletonDescription& desc) {
  SkeletonInfo info;
  if (desc.joints_size() == 0) return Error{"skeleton: no joints"};
  if (!(desc.metres_per_unit() > 0) || !std::isfinite(desc.metres_per_unit())) {
    return Error{"skeleton: metres_per_unit must be positive"};
  }
  if (!(desc.frame_rate() > 0) || desc.frame_rate() > 1000) {
    return Error{"skeleton: frame_rate out of range"};
  }
  Skeleton& sk = info.skeleton;
  for (int i = 0; i < desc.joints_size(); ++i) {
    const wire::SkeletonJoint& w = desc.joints(i);
    const std::string where = "skeleton joint " + std::to_string(i) + " ('" + w.name() + "')";
    if ((i == 0) != (w.parent() < 0) || w.parent() >= i) {
      return Error{where + ": parent " + std::to_string(w.parent()) + " is not an earlier joint"};
    }
    if (!w.has_offset() || !Finite(w.offset())) return Error{where + ": offset not finite"};
    Joint j;
    j.name = w.name();
    j.parent = w.parent();
    j.offset = FromWire(w.offset());
    j.is_end_site = w.end_site();
    j.first_channel = sk.channel_count;
    std::istringstream in(w.channels());
    for (std::string name; in >> name;) {
      std::optional<Channel> c = ChannelFromName(name);
      if (!c) return Error{where + ": unknown channel '" + name + "'"};
      j.channels.push_back(*c);
    }
    if (j.is_end_site != j.channels.empty()) {
      return Error{where + ": end sites, and only they, have no channels"};
    }
    sk.channel_count += static_cast<int>(j.channels.size());
    sk.joints.push_back(std::move(j));
    const bool t_pose = w.t_pose_size() > 0;
    if ((t_pose && w.t_pose_size() != 4) || (i > 0 && t_pose == info.t_pose.empty())) {
      return Error{where + ": t_pose has " + std::to_string(w.t_pose_size()) +
                   " values; 4 on every joint, or none on any"};
    }
    if (t_pose) {
      const glm::dquat q(w.t_pose(0), w.t_pose(1), w.t_pose(2), w.t_pose(3));
      const double norm = glm::length(q);
      if (!std::isfinite(norm) || std::abs(norm - 1) > 1e-3) {
        return Error{where + ": t_pose is not a unit rotation"};
      }
      info.t_pose.push_back(q / norm);
    }
    if (w.humanoid().empty()) continue;
    if (!IsHumanoidBone(w.humanoid())) {
      return Error{where + ": humanoid '" + LogText(w.humanoid()) +
                   "' is not a Unity HumanBodyBones name"};
    }
    if (std::find(info.humanoid.begin(), info.humanoid.end(), w.humanoid()) !=
        info.humanoid.end()) {
      return Error{where + ": humanoid '" + w.humanoid() + "' is another joint's already"};
    }
    info.humanoid.resize(sk.joints.size());
    info.humanoid.back() = w.humanoid();
  }
  info.humanoid.resize(info.humanoid.empty() ? 0 : sk.joints.size());
  info.metres_per_unit = desc.metres_per_unit();
  info.frame_rate = desc.frame_rate();
  info.action_labels.assign(desc.action_labels().begin(), desc.action_labels().end());
  info.filter_latency_frames = desc.filter_latency_frames();
  info.name = desc.name();
  return info;
}

void PoseToWire(const glm::dvec3& root, std::span<const glm::dquat> rotations,
                wire::PoseFrame* out) {
  ToWire(root, out->mutable_root_position());
  auto* r = out->mutable_rotations();
  r->Clear();
  r->Reserve(static_cast<int>(rotations.size() * 4));
  for (const glm::dquat& q : rotations) {
    r->Add(static_cast<float>(q.w));
    r->Add(static_cast<float>(q.x));
    r->Add(static_cast<float>(q.y));
    r->Add(static_cast<float>(q.z));
  }
}

Status ValidatePose(const wire::PoseFrame& pose, const SkeletonInfo& skeleton) {
  const size_t joints = skeleton.skeleton.joints.size();
  if (static_cast<size_t>(pose.rotations_size()) != 4 * joints) {
    return Error{"pose " + std::to_string(pose.sequence()) + ": " +
                 std::to_string(pose.rotations_size()) + " rotation values for " +
                 std::to_string(joints) + " joints"};
  }
  if (!pose.has_root_position() || !Finite(pose.root_position())) {
    return Error{"pose " + std::to_string(pose.sequence()) +
                 ": root position missing or not finite"};
  }
  for (float v : pose.rotations()) {
    if (!std::isfinite(v))
      return Error{"pose " + std::to_string(pose.sequence()) + ": rotation not finite"};
  }
  if (!skeleton.action_labels.empty() && pose.action() >= skeleton.action_labels.size()) {
    return Error{"pose " + std::to_string(pose.sequence()) + ": action index out of range"};
  }
  return {};
}

void PoseFromWire(const wire::PoseFrame& pose, glm::dvec3* root,
                  std::vector<glm::dquat>* rotations) {
  *root = FromWire(pose.root_position());
  rotations->resize(static_cast<size_t>(pose.rotations_size() / 4));
  for (size_t j = 0; j < rotations->size(); ++j) {
    const float* q = pose.rotations().data() + 4 * j;
    const glm::dquat r(q[0], q[1], q[2], q[3]);
    const double n = glm::length(r);
    (*rotations)[j] = n > 1e-9 ? r / n : glm::dquat(1, 0, 0, 0);
  }
}

}  // namespace posewatch
