#include "server/reconstruction/energy/energy_terms.h"

#include <algorithm>
#include <cmath>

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

ceres::CostFunction* PositionTerm::Create(const Chain& chain, std::vector<Part> parts,
                                          const std::vector<double*>& joint_blocks,
                                          std::vector<double*>* blocks) {
  blocks->clear();
  Chain bound = BindChain(chain, joint_blocks, blocks);
  const int residuals = 3 * static_cast<int>(parts.size());
  return Dynamic(new PositionTerm{std::move(bound), std::move(parts)}, blocks->size(), residuals);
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
