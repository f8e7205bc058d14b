#include "server/reconstruction/energy/dense_least_squares.h"

#include <algorithm>

namespace posewatch {
namespace {

// Ceres' defaults (Solver::Options): the first trust region, the bounds of
// the LM diagonal, the least relative decrease of an accepted step.
constexpr double kRadius = 1e4, kMinDiagonal = 1e-6, kMaxDiagonal = 1e32;
constexpr double kMinRelativeDecrease = 1e-3;

}  // namespace

DenseLeastSquares::DenseLeastSquares(double* parameters, int size)
    : x_(parameters),
      n_(size),
      normal_(size, size),
      gradient_(size),
      step_(size),
      start_(size),
      diagonal_(size),
      product_(size),
      llt_(size) {}

bool DenseLeastSquares::AddResidualBlock(ceres::CostFunction* cost, std::vector<double*> blocks) {
  Block b;
  b.cost.reset(cost);
  const int m = cost->num_residuals();
  b.residuals.resize(m);
  const std::vector<int32_t>& sizes = cost->parameter_block_sizes();
  if (sizes.size() != blocks.size()) return false;
  for (size_t k = 0; k < blocks.size(); ++k) {
    const long column = blocks[k] - x_;
    if (sizes[k] != 3 || column < 0 || column + 3 > n_) return false;
    b.params.push_back(blocks[k]);
    b.columns.push_back(static_cast<int>(column));
    b.jacobian.emplace_back(m, 3);
  }
  for (auto& j : b.jacobian) b.jacobians.push_back(j.data());
  blocks_.push_back(std::move(b));
  return true;
}

bool DenseLeastSquares::Evaluate(bool with_jacobians, double* cost) {
  *cost = 0;
  for (Block& b : blocks_) {
    if (!b.cost->Evaluate(b.params.data(), b.residuals.data(),
                          with_jacobians ? b.jacobians.data() : nullptr)) {
      return false;
    }
    *cost += 0.5 * b.residuals.squaredNorm();
  }
  return true;
}

double DenseLeastSquares::Cost() {
  double cost = 0;
  return Evaluate(false, &cost) ? cost : 0;
}

double DenseLeastSquares::Step() {
  double cost = 0;
  if (!Evaluate(true, &cost) || cost <= 0) return 0;
  normal_.setZero();
  gradient_.setZero();
  for (const Block& b : blocks_) {
    for (size_t p = 0; p < b.jacobian.size(); ++p) {
      gradient_.segment<3>(b.columns[p]).noalias() += b.jacobian[p].transpose() * b.residuals;
      for (size_t q = 0; q < b.jacobian.size(); ++q) {
        normal_.block<3, 3>(b.columns[p], b.columns[q]).noalias() +=
            b.jacobian[p].transpose() * b.jacobian[q];
      }
    }
  }
  // (J^T J + D^2 / radius) step = -J^T r, D^2 the clamped column norms.
  diagonal_ = normal_.diagonal().cwiseMax(kMinDiagonal).cwiseMin(kMaxDiagonal) / kRadius;
  normal_.diagonal() += diagonal_;
  llt_.compute(normal_);
  if (llt_.info() != Eigen::Success) return 0;
  step_ = -gradient_;
  llt_.solveInPlace(step_);
  // What the linear model promises (with the damping taken out again, as
  // Ceres' model cost change is of J alone).
  normal_.diagonal() -= diagonal_;
  product_.noalias() = normal_ * step_;
  const double model = -(gradient_.dot(step_) + 0.5 * step_.dot(product_));
  if (!(model > 0)) return 0;
  Eigen::Map<Eigen::VectorXd> x(x_, n_);
  start_ = x;
  x += step_;
  double after = 0;
  if (!Evaluate(false, &after) || !((cost - after) / model >= kMinRelativeDecrease)) {
    x = start_;
    return 0;
  }
  return (cost - after) / cost;
}

}  // namespace posewatch
