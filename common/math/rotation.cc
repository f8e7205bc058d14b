#include "common/math/rotation.h"

#include <cmath>

#define GLM_ENABLE_EXPERIMENTAL
#include <glm/gtx/euler_angles.hpp>

namespace posewatch {
namespace {

glm::dvec3 Axis(int a) {
  glm::dvec3 v(0.0);
  v[a] = 1.0;
  return v;
}

// Angles about AXES[0..n) in turn, each the twist of what the earlier ones
// left (exact for one axis, the closest fit for more).
void PeelAxes(glm::dquat rest, const int* axes, const size_t* slot, int n,
              std::span<double> values) {
  for (int k = 0; k < n; ++k) {
    const glm::dvec3 axis = Axis(axes[k]);
    const double angle = TwistAngle(rest, axis);
    values[slot[k]] = glm::degrees(angle);
    rest = glm::inverse(glm::angleAxis(angle, axis)) * rest;
  }
}

}  // namespace

double TwistAngle(const glm::dquat& q, const glm::dvec3& axis) {
  double angle = 2.0 * std::atan2(glm::dot(glm::dvec3(q.x, q.y, q.z), axis), q.w);
  if (angle > glm::pi<double>()) angle -= 2.0 * glm::pi<double>();
  if (angle < -glm::pi<double>()) angle += 2.0 * glm::pi<double>();
  return angle;
}

glm::dquat Twist(const glm::dquat& q, const glm::dvec3& axis) {
  return glm::angleAxis(TwistAngle(q, axis), axis);
}

glm::dquat RotationFromChannels(std::span<const Channel> channels, std::span<const double> values) {
  glm::dquat q(1, 0, 0, 0);
  for (size_t i = 0; i < channels.size(); ++i) {
    if (!IsRotation(channels[i])) continue;
    q = q * glm::angleAxis(glm::radians(values[i]), Axis(ChannelAxis(channels[i])));
  }
  return q;
}

void ChannelsFromRotation(std::span<const Channel> channels, const glm::dquat& q,
                          std::span<double> values) {
  int axes[3];
  size_t slot[3];
  int n = 0;
  for (size_t i = 0; i < channels.size() && n < 3; ++i) {
    if (IsRotation(channels[i])) {
      axes[n] = ChannelAxis(channels[i]);
      slot[n++] = i;
    }
  }
  if (n == 0) return;
  if (n < 3) {
    // Fewer than three rotation channels cannot hold an arbitrary rotation:
    // keep the part about the channels' own axes.
    PeelAxes(q, axes, slot, n, values);
    return;
  }
  const glm::dmat4 m = glm::mat4_cast(q);
  double a = 0, b = 0, c = 0;
  const int code = axes[0] * 100 + axes[1] * 10 + axes[2];
  switch (code) {
    case 12:
      glm::extractEulerAngleXYZ(m, a, b, c);
      break;
    case 21:
      glm::extractEulerAngleXZY(m, a, b, c);
      break;
    case 102:
      glm::extractEulerAngleYXZ(m, a, b, c);
      break;
    case 120:
      glm::extractEulerAngleYZX(m, a, b, c);
      break;
    case 201:
      glm::extractEulerAngleZXY(m, a, b, c);
      break;
    case 210:
      glm::extractEulerAngleZYX(m, a, b, c);
      break;
    default:
      // Repeated axes (e.g. "Zrotation Xrotation Zrotation").
      PeelAxes(q, axes, slot, 3, values);
      return;
  }
  values[slot[0]] = glm::degrees(a);
  values[slot[1]] = glm::degrees(b);
  values[slot[2]] = glm::degrees(c);
}

glm::dvec3 LogMap(const glm::dquat& q_in) {
  glm::dquat q = q_in.w < 0 ? -q_in : q_in;
  const glm::dvec3 v(q.x, q.y, q.z);
  const double s = glm::length(v);
  if (s < 1e-12) return 2.0 * v;
  return v * (2.0 * std::atan2(s, q.w) / s);
}

glm::dquat ExpMap(const glm::dvec3& r) {
  const double angle = glm::length(r);
  if (angle < 1e-12) return glm::normalize(glm::dquat(1.0, 0.5 * r.x, 0.5 * r.y, 0.5 * r.z));
  return glm::angleAxis(angle, r / angle);
}

double AngleBetween(const glm::dquat& a, const glm::dquat& b) {
  return glm::length(LogMap(glm::inverse(a) * b));
}

glm::dquat HeadingRotation(const glm::dvec3& from, const glm::dvec3& to, const glm::dvec3& up) {
  const glm::dvec3 f = from - glm::dot(from, up) * up;
  const glm::dvec3 t = to - glm::dot(to, up) * up;
  if (glm::length(f) < 1e-12 || glm::length(t) < 1e-12) return glm::dquat(1, 0, 0, 0);
  const double angle = std::atan2(glm::dot(glm::cross(f, t), up), glm::dot(f, t));
  return glm::angleAxis(angle, up);
}

}  // namespace posewatch
