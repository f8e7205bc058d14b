#pragma once
// Sends poses to an avatar tool over VMC: OSC over UDP (liblo), one bundle
// per pose with /VMC/Ext/OK, /VMC/Ext/T, /VMC/Ext/Root/Pos and a
// /VMC/Ext/Bone/Pos per humanoid bone. UDP: nothing waits for the receiver,
// and a pose that is lost is replaced by the next.

#include <memory>
#include <optional>
#include <string>

#include "common/util/result.h"
#include "proto/vmc/vmc_pose.h"

namespace posewatch {

inline constexpr int kVmcDefaultPort = 39539;

class VmcSender {
 public:
  // HOST[:PORT] or [IPV6][:PORT], port 39539 when left out; the name is
  // resolved here, once (an error when it does not resolve).
  static Result<std::unique_ptr<VmcSender>> Open(const std::string& address);
  // The same address with its name resolved (numeric, so that opening it
  // needs no lookup): "1.2.3.4:39539" or "[::1]:39539".
  static Result<std::string> Resolve(const std::string& address);
  // Whether ADDRESS is well formed (no lookup); its host and port.
  static Status Parse(const std::string& address, std::string* host = nullptr,
                      std::string* port = nullptr);
  ~VmcSender();
  VmcSender(const VmcSender&) = delete;
  VmcSender& operator=(const VmcSender&) = delete;

  // POSE of SKELETON (another skeleton than the last is taken up afresh).
  // An error is returned when it first happens, not again for every pose
  // while it lasts (a receiver that is down, a skeleton without humanoid bones).
  Status Send(const SkeletonInfo& skeleton, const wire::PoseFrame& pose);

  const std::string& address() const { return address_; }  // numeric

 private:
  VmcSender(std::string address, void* lo_address)
      : address_(std::move(address)), lo_(lo_address) {}
  Status SendPose(const SkeletonInfo& skeleton, const wire::PoseFrame& pose);

  std::string address_;
  void* lo_;  // lo_address: liblo's header stays out of ours
  // The skeleton POSE_ was made for.
  std::string skeleton_name_;
  size_t skeleton_joints_ = 0, skeleton_humanoid_ = 0;
  std::vector<glm::dquat> skeleton_t_pose_;  // a restarted server's may differ
  std::string skeleton_error_;               // why no pose can be sent for it
  std::optional<VmcPose> pose_;
  std::string last_error_;
  glm::dvec3 root_{};
  std::vector<glm::dquat> rotations_;
};

}  // namespace posewatch
