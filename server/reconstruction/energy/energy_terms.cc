#include "server/reconstruction/energy/energy_terms.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <ceres/rotation.h>

#include "common/math/rotation.h"

namespace posewatch {

Chain BindChain(const Chain& chain, const std::vector<double*>& joint_blocks,
                std::vector<double*>* blocks) {
  Chain out = chain;
  for (ChainLink& link : out) {
    double* block = joint_blocks[link.joint];
    if (block == nullptr) {
      link.param = -1;
      continue;
    }
    auto it = std::find(blocks->begin(), blocks->end(), block);
    if (it == blocks->end()) it = blocks->insert(blocks->end(), block);
    link.param = static_cast<int>(it - blocks->begin());
  }
  return out;
}

void PooledTargets::Clear() {
  std::fill(target_.begin(), target_.end(), 0.0);
  std::fill(weight_.begin(), weight_.end(), 0.0);
}

void PooledTargets::Add(size_t term, double weight, const double* target) {
  for (int k = 0; k < 3; ++k) target_[3 * term + k] += weight * target[k];
  weight_[term] += weight;
}

void PooledTargets::Finish() {
  for (size_t t = 0; t < weight_.size(); ++t) {
    // No weight: the term is zero wherever its target is.
    const double inv = weight_[t] > 0 ? 1.0 / weight_[t] : 0.0;
    for (int k = 0; k < 3; ++k) target_[3 * t + k] *= inv;
  }
}

double KernelWeight(double w, double length, double floor) {
  const double x = std::max(length, floor);
  return w / (4.0 * x * std::sqrt(x));
}

ceres::CostFunction* PoseTerm::Create(const double* target, const double* weight) {
  return new PoseTerm(target, weight);
}

bool PoseTerm::Evaluate(double const* const* params, double* residuals, double** jacobians) const {
  const double s = std::sqrt(*weight_);
  for (int k = 0; k < 3; ++k) residuals[k] = s * (params[0][k] - target_[k]);
  if (jacobians != nullptr && jacobians[0] != nullptr) {
    for (int i = 0; i < 9; ++i) jacobians[0][i] = i % 4 == 0 ? s : 0.0;  // row-major s I
  }
  return true;
}

namespace {

// A chain at given blocks: each link's global rotation and the position of
// its joint, and where the chain ends.
struct ChainPose {
  std::vector<glm::dquat> rotation;
  std::vector<glm::dvec3> joint;
  glm::dquat end_rotation{1, 0, 0, 0};
  glm::dvec3 end{0.0};
};

// Scratch poses per thread: sized by the longest chain met, so a solve
// allocates nothing once warm, whatever the skeleton's depth.
ChainPose& Scratch(int which) {
  thread_local std::array<ChainPose, 2> poses;
  return poses[which];
}

const ChainPose& Forward(const Chain& chain, double const* const* params, int which) {
  ChainPose& out = Scratch(which);
  out.rotation.resize(chain.size());
  out.joint.resize(chain.size());
  glm::dquat r(1, 0, 0, 0);
  glm::dvec3 x(0.0);
  for (size_t k = 0; k < chain.size(); ++k) {
    const ChainLink& link = chain[k];
    glm::dquat q = *link.rest;
    if (link.param >= 0) {
      const double* d = params[link.param];
      q = q * ExpMap(glm::dvec3(d[0], d[1], d[2]));
    }
    r = r * q;
    out.rotation[k] = r;
    out.joint[k] = x;
    x += r * link.offset;
  }
  out.end_rotation = r;
  out.end = x;
  return out;
}

void ClearJacobians(const ceres::CostFunction& cost, double** jacobians) {
  const int rows = cost.num_residuals();
  for (size_t b = 0; b < cost.parameter_block_sizes().size(); ++b) {
    if (jacobians[b]) std::fill(jacobians[b], jacobians[b] + rows * 3, 0.0);
  }
}

// For every optimised link of CHAIN whose Jacobian is wanted and every
// component c of its block: F(link, c, axis, jacobian), AXIS the world
// rotation vector that a unit step of the component turns the rest of the
// chain by, R_k Jr(delta_k) e_c (Jr: the right Jacobian of Exp).
template <class F>
void ForEachAxis(const Chain& chain, const ChainPose& pose, double const* const* params,
                 double** jacobians, F&& f) {
  for (size_t k = 0; k < chain.size(); ++k) {
    const ChainLink& link = chain[k];
    if (link.param < 0 || !jacobians[link.param]) continue;
    const double* d = params[link.param];
    const glm::dvec3 phi(d[0], d[1], d[2]);
    const double t2 = glm::dot(phi, phi), t = std::sqrt(t2);
    // Jr(phi) e = e - a phi x e + b phi x (phi x e); series near zero.
    const double a = t < 1e-4 ? 0.5 - t2 / 24 : (1 - std::cos(t)) / t2;
    const double b = t < 1e-4 ? 1.0 / 6 - t2 / 120 : (t - std::sin(t)) / (t2 * t);
    for (int c = 0; c < 3; ++c) {
      glm::dvec3 e(0.0);
      e[c] = 1;
      const glm::dvec3 pe = glm::cross(phi, e);
      f(k, c, pose.rotation[k] * (e - a * pe + b * glm::cross(phi, pe)), jacobians[link.param]);
    }
  }
}

}  // namespace

PositionTerm::PositionTerm(Chain chain, std::vector<Part> parts, int blocks)
    : chain_(std::move(chain)), parts_(std::move(parts)) {
  for (int b = 0; b < blocks; ++b) mutable_parameter_block_sizes()->push_back(3);
  set_num_residuals(3 * static_cast<int>(parts_.size()));
}

ceres::CostFunction* PositionTerm::Create(const Chain& chain, std::vector<Part> parts,
                                          const std::vector<double*>& joint_blocks,
                                          std::vector<double*>* blocks) {
  blocks->clear();
  Chain bound = BindChain(chain, joint_blocks, blocks);
  return new PositionTerm(std::move(bound), std::move(parts), static_cast<int>(blocks->size()));
}

bool PositionTerm::Evaluate(double const* const* params, double* residuals,
                            double** jacobians) const {
  const ChainPose& pose = Forward(chain_, params, 0);
  for (size_t i = 0; i < parts_.size(); ++i) {
    const Part& p = parts_[i];
    const double s = std::sqrt(*p.weight);
    for (int c = 0; c < 3; ++c)
      residuals[3 * i + c] = s * (pose.end[c] + p.offset[c] - p.target[c]);
  }
  if (!jacobians) return true;
  ClearJacobians(*this, jacobians);
  // The rest of the chain turns about the link's joint.
  ForEachAxis(chain_, pose, params, jacobians,
              [&](size_t k, int c, const glm::dvec3& axis, double* jac) {
                const glm::dvec3 dx = glm::cross(axis, pose.end - pose.joint[k]);
                for (size_t i = 0; i < parts_.size(); ++i) {
                  const double s = std::sqrt(*parts_[i].weight);
                  for (int row = 0; row < 3; ++row) jac[(3 * i + row) * 3 + c] = s * dx[row];
                }
              });
  return true;
}

OrientationTerm::OrientationTerm(Chain reference, Chain site, const double* measured,
                                 const double* weight, int blocks)
    : reference_(std::move(reference)),
      site_(std::move(site)),
      measured_(measured),
      weight_(weight) {
  for (int b = 0; b < blocks; ++b) mutable_parameter_block_sizes()->push_back(3);
  set_num_residuals(3);
}

ceres::CostFunction* OrientationTerm::Create(const Chain& reference, const Chain& site,
                                             const double* measured, const double* weight,
                                             const std::vector<double*>& joint_blocks,
                                             std::vector<double*>* blocks) {
  blocks->clear();
  Chain ref = BindChain(reference, joint_blocks, blocks);
  Chain s = BindChain(site, joint_blocks, blocks);
  return new OrientationTerm(std::move(ref), std::move(s), measured, weight,
                             static_cast<int>(blocks->size()));
}

bool OrientationTerm::Evaluate(double const* const* params, double* residuals,
                               double** jacobians) const {
  const ChainPose& ref = Forward(reference_, params, 0);
  const ChainPose& site = Forward(site_, params, 1);
  const glm::dquat measured(measured_[0], measured_[1], measured_[2], measured_[3]);
  glm::dquat err = glm::inverse(measured) * glm::inverse(ref.end_rotation) * site.end_rotation;
  if (err.w < 0) err = -err;
  const double q[4] = {err.w, err.x, err.y, err.z};
  double d[3];
  ceres::QuaternionToAngleAxis(q, d);
  const double s = std::sqrt(*weight_);
  for (int c = 0; c < 3; ++c) residuals[c] = s * d[c];
  if (!jacobians) return true;
  ClearJacobians(*this, jacobians);
  // Jr^-1(phi) u = u + phi x u / 2 + g phi x (phi x u); series near zero.
  const glm::dvec3 phi(d[0], d[1], d[2]);
  const double t2 = glm::dot(phi, phi), t = std::sqrt(t2);
  // (1 + cos t) / sin t written as cot(t / 2): finite up to t = pi.
  const double g = t < 1e-4 ? 1.0 / 12 + t2 / 720 : 1 / t2 - 1 / (2 * t * std::tan(t / 2));
  const glm::dquat inv_site = glm::inverse(site.end_rotation);
  const auto add = [&](double sign) {
    return [&, sign](size_t, int c, const glm::dvec3& axis, double* jac) {
      const glm::dvec3 u = sign * (inv_site * axis);
      const glm::dvec3 pu = glm::cross(phi, u);
      const glm::dvec3 dd = u + 0.5 * pu + g * glm::cross(phi, pu);
      for (int row = 0; row < 3; ++row) jac[row * 3 + c] += s * dd[row];
    };
  };
  ForEachAxis(site_, site, params, jacobians, add(1.0));
  ForEachAxis(reference_, ref, params, jacobians, add(-1.0));
  return true;
}

TiltTerm::TiltTerm(Chain site, const double* up, const double* measured, const double* weight,
                   int blocks)
    : site_(std::move(site)), up_(up), measured_(measured), weight_(weight) {
  for (int b = 0; b < blocks; ++b) mutable_parameter_block_sizes()->push_back(3);
  set_num_residuals(3);
}

ceres::CostFunction* TiltTerm::Create(const Chain& site, const double* up, const double* measured,
                                      const double* weight,
                                      const std::vector<double*>& joint_blocks,
                                      std::vector<double*>* blocks) {
  blocks->clear();
  Chain s = BindChain(site, joint_blocks, blocks);
  return new TiltTerm(std::move(s), up, measured, weight, static_cast<int>(blocks->size()));
}

bool TiltTerm::Evaluate(double const* const* params, double* residuals, double** jacobians) const {
  const ChainPose& pose = Forward(site_, params, 0);
  const glm::dvec3 up(up_[0], up_[1], up_[2]);
  const glm::dquat inv = glm::inverse(pose.end_rotation);
  const glm::dvec3 local = inv * up;
  const double s = std::sqrt(*weight_);
  for (int c = 0; c < 3; ++c) residuals[c] = s * (local[c] - measured_[c]);
  if (!jacobians) return true;
  ClearJacobians(*this, jacobians);
  // The site turned by w sees up turned by -w: d(R^-1 up) = R^-1 (up x w).
  ForEachAxis(site_, pose, params, jacobians,
              [&](size_t, int c, const glm::dvec3& axis, double* jac) {
                const glm::dvec3 dd = inv * glm::cross(up, axis);
                for (int row = 0; row < 3; ++row) jac[row * 3 + c] = s * dd[row];
              });
  return true;
}

}  // namespace posewatch
