#include "server/reconstruction/energy/energy_terms.h"

#include <algorithm>
#include <array>
#include <cmath>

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

namespace {

template <class Functor>
ceres::CostFunction* Dynamic(Functor* f, size_t blocks, int residuals) {
  auto* cost = new ceres::DynamicAutoDiffCostFunction<Functor, 4>(f);
  for (size_t i = 0; i < blocks; ++i) cost->AddParameterBlock(3);
  cost->SetNumResiduals(residuals);
  return cost;
}

}  // namespace

ceres::CostFunction* PoseTerm::Create(const double* target, const double* weight) {
  return Dynamic(new PoseTerm{target, weight}, 1, 3);
}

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
  // Forward: each link's global rotation and joint position (a chain is a
  // handful of links; the arrays stay on the stack).
  constexpr size_t kMaxLinks = 64;
  if (chain_.size() > kMaxLinks) return false;
  std::array<glm::dquat, kMaxLinks> rotation;
  std::array<glm::dvec3, kMaxLinks> joint;
  glm::dquat r(1, 0, 0, 0);
  glm::dvec3 x(0.0);
  for (size_t k = 0; k < chain_.size(); ++k) {
    const ChainLink& link = chain_[k];
    glm::dquat q = *link.rest;
    if (link.param >= 0) {
      const double* d = params[link.param];
      q = q * ExpMap(glm::dvec3(d[0], d[1], d[2]));
    }
    r = r * q;
    rotation[k] = r;
    joint[k] = x;
    x += r * link.offset;
  }
  for (size_t i = 0; i < parts_.size(); ++i) {
    const Part& p = parts_[i];
    const double s = std::sqrt(*p.weight);
    for (int c = 0; c < 3; ++c) residuals[3 * i + c] = s * (x[c] + p.offset[c] - p.target[c]);
  }
  if (!jacobians) return true;
  const int rows = num_residuals();
  for (size_t b = 0; b < parameter_block_sizes().size(); ++b) {
    if (jacobians[b]) std::fill(jacobians[b], jacobians[b] + rows * 3, 0.0);
  }
  for (size_t k = 0; k < chain_.size(); ++k) {
    const ChainLink& link = chain_[k];
    if (link.param < 0 || !jacobians[link.param]) continue;
    const double* d = params[link.param];
    const glm::dvec3 phi(d[0], d[1], d[2]);
    const double t2 = glm::dot(phi, phi), t = std::sqrt(t2);
    // Jr(phi) e = e - a phi x e + b phi x (phi x e); series near zero.
    const double a = t < 1e-4 ? 0.5 - t2 / 24 : (1 - std::cos(t)) / t2;
    const double b2 = t < 1e-4 ? 1.0 / 6 - t2 / 120 : (t - std::sin(t)) / (t2 * t);
    const glm::dvec3 arm = x - joint[k];
    double* jac = jacobians[link.param];
    for (int c = 0; c < 3; ++c) {
      glm::dvec3 e(0.0);
      e[c] = 1;
      const glm::dvec3 pe = glm::cross(phi, e);
      const glm::dvec3 dx = glm::cross(rotation[k] * (e - a * pe + b2 * glm::cross(phi, pe)), arm);
      for (size_t i = 0; i < parts_.size(); ++i) {
        const double s = std::sqrt(*parts_[i].weight);
        for (int row = 0; row < 3; ++row) jac[(3 * i + row) * 3 + c] = s * dx[row];
      }
    }
  }
  return true;
}

ceres::CostFunction* OrientationTerm::Create(const Chain& reference, const Chain& site,
                                             const double* measured, const double* weight,
                                             const std::vector<double*>& joint_blocks,
                                             std::vector<double*>* blocks) {
  blocks->clear();
  Chain ref = BindChain(reference, joint_blocks, blocks);
  Chain s = BindChain(site, joint_blocks, blocks);
  return Dynamic(new OrientationTerm{std::move(ref), std::move(s), measured, weight},
                 blocks->size(), 3);
}

ceres::CostFunction* TiltTerm::Create(const Chain& site, const double* up, const double* measured,
                                      const double* weight,
                                      const std::vector<double*>& joint_blocks,
                                      std::vector<double*>* blocks) {
  blocks->clear();
  Chain s = BindChain(site, joint_blocks, blocks);
  return Dynamic(new TiltTerm{std::move(s), up, measured, weight}, blocks->size(), 3);
}

}  // namespace posewatch
