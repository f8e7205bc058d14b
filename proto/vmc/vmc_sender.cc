#include "proto/vmc/vmc_sender.h"

#include <lo/lo.h>
#include <netdb.h>
#include <sys/socket.h>

namespace posewatch {
namespace {

// Adds ADDRESS NAME px py pz qx qy qz qw (VMC's order: the quaternion's w last).
void AddTransform(lo_bundle bundle, const char* address, const std::string& name,
                  const glm::vec3& p, const glm::quat& q) {
  lo_message m = lo_message_new();
  lo_message_add_string(m, name.c_str());
  for (float f : {p.x, p.y, p.z, q.x, q.y, q.z, q.w}) lo_message_add_float(m, f);
  lo_bundle_add_message(bundle, address, m);
}

}  // namespace

Status VmcSender::Parse(const std::string& address, std::string* host_out, std::string* port_out) {
  // HOST, HOST:PORT, [V6], [V6]:PORT; a bare V6 address has colons of its own.
  std::string host = address, port = std::to_string(kVmcDefaultPort);
  if (!address.empty() && address[0] == '[') {
    const size_t close = address.find(']');
    if (close == std::string::npos) return Error{"VMC address '" + address + "': no ']'"};
    host = address.substr(1, close - 1);
    if (close + 1 < address.size()) {
      if (address[close + 1] != ':') return Error{"VMC address '" + address + "': ':' after ']'"};
      port = address.substr(close + 2);
    }
  } else if (const size_t colon = address.find(':');
             colon != std::string::npos && address.find(':', colon + 1) == std::string::npos) {
    host = address.substr(0, colon);
    port = address.substr(colon + 1);
  }
  if (host.empty()) return Error{"VMC address '" + address + "': no host"};
  if (port.empty() || port.size() > 5 ||
      port.find_first_not_of("0123456789") != std::string::npos || std::stoi(port) == 0 ||
      std::stoi(port) > 65535) {
    return Error{"VMC address '" + address + "': the port must be 1-65535"};
  }
  if (host_out) *host_out = host;
  if (port_out) *port_out = port;
  return {};
}

namespace {

// HOST:PORT, brackets around an IPv6 host.
std::string Joined(const std::string& host, const std::string& port) {
  return (host.find(':') == std::string::npos ? host : "[" + host + "]") + ":" + port;
}

// ADDRESS with its name looked up: a numeric host, and the port.
Status ResolveParts(const std::string& address, std::string* host, std::string* port) {
  if (Status s = VmcSender::Parse(address, host, port); !s) return s;
  // Resolved once, here: liblo would look the name up again on every send,
  // and a slow or failing lookup would stall the thread that sends poses.
  addrinfo hints{};
  hints.ai_socktype = SOCK_DGRAM;
  // IPv4 unless an IPv6 address is given: avatar tools listen on IPv4, and
  // a name's first answer may well be IPv6 (localhost is ::1 here).
  hints.ai_family = host->find(':') == std::string::npos ? AF_INET : AF_INET6;
  addrinfo* found = nullptr;
  if (const int rc = getaddrinfo(host->c_str(), port->c_str(), &hints, &found); rc != 0) {
    return Error{"VMC address '" + address + "': " + gai_strerror(rc)};
  }
  char numeric[NI_MAXHOST];
  const int rc = getnameinfo(found->ai_addr, found->ai_addrlen, numeric, sizeof numeric, nullptr, 0,
                             NI_NUMERICHOST);
  freeaddrinfo(found);
  if (rc != 0) return Error{"VMC address '" + address + "': " + gai_strerror(rc)};
  *host = numeric;
  return {};
}

}  // namespace

Result<std::string> VmcSender::Resolve(const std::string& address) {
  std::string host, port;
  if (Status s = ResolveParts(address, &host, &port); !s) return s.error();
  return Joined(host, port);
}

Result<std::unique_ptr<VmcSender>> VmcSender::Open(const std::string& address) {
  std::string host, port;
  if (Status s = ResolveParts(address, &host, &port); !s) return s.error();
  lo_address lo = lo_address_new(host.c_str(), port.c_str());
  if (lo == nullptr) return Error{"VMC address '" + address + "': liblo cannot use it"};
  return std::unique_ptr<VmcSender>(new VmcSender(Joined(host, port), lo));
}

VmcSender::~VmcSender() {
  lo_address_free(static_cast<lo_address>(lo_));
}

Status VmcSender::Send(const SkeletonInfo& skeleton, const wire::PoseFrame& pose) {
  Status sent = SendPose(skeleton, pose);
  if (sent) {
    last_error_.clear();
    return sent;
  }
  if (sent.error().message == last_error_) return {};
  last_error_ = sent.error().message;
  return sent;
}

Status VmcSender::SendPose(const SkeletonInfo& skeleton, const wire::PoseFrame& pose) {
  if (skeleton.name != skeleton_name_ || skeleton.skeleton.joints.size() != skeleton_joints_ ||
      skeleton.humanoid.size() != skeleton_humanoid_ || skeleton.t_pose != skeleton_t_pose_) {
    skeleton_name_ = skeleton.name;
    skeleton_joints_ = skeleton.skeleton.joints.size();
    skeleton_humanoid_ = skeleton.humanoid.size();
    skeleton_t_pose_ = skeleton.t_pose;
    Result<VmcPose> made = VmcPose::Create(skeleton);
    if (made) {
      pose_ = std::move(*made);
    } else {
      pose_.reset();
      skeleton_error_ = made.error().message;
    }
  }
  if (!pose_) {
    // Said when the skeleton came; not built again for every pose.
    if (skeleton_error_.empty()) return {};
    Status once = Error{std::move(skeleton_error_)};
    skeleton_error_.clear();
    return once;
  }
  PoseFromWire(pose, &root_, &rotations_);
  const std::vector<VmcBone>& bones = pose_->Compute(root_, rotations_);
  if (bones.empty()) return Error{"VMC: the pose does not fit the skeleton"};
  const lo_timetag now{0, 1};  // LO_TT_IMMEDIATE, which is a C compound literal
  lo_bundle bundle = lo_bundle_new(now);
  lo_message ok = lo_message_new();
  lo_message_add_int32(ok, 1);  // an avatar is loaded
  lo_bundle_add_message(bundle, "/VMC/Ext/OK", ok);
  lo_message t = lo_message_new();
  lo_message_add_float(t, static_cast<float>(pose.time()));
  lo_bundle_add_message(bundle, "/VMC/Ext/T", t);
  AddTransform(bundle, "/VMC/Ext/Root/Pos", "root", {0, 0, 0}, {1, 0, 0, 0});
  for (const VmcBone& b : bones)
    AddTransform(bundle, "/VMC/Ext/Bone/Pos", b.name, b.position, b.rotation);
  const int sent = lo_send_bundle(static_cast<lo_address>(lo_), bundle);
  lo_bundle_free_recursive(bundle);
  if (sent < 0) {
    return Error{"VMC to " + address_ + ": " +
                 std::string(lo_address_errstr(static_cast<lo_address>(lo_)))};
  }
  return {};
}

}  // namespace posewatch
