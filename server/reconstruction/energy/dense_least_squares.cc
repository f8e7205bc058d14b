#include "server/reconstruction/energy/dense_least_squares.h"

#include <algorithm>
#include <cmath>
#include <functional>

namespace posewatch {
namespace {

// Ceres' defaults (Solver::Options): the trust region's first and largest
// radius, the bounds of the LM diagonal, the least relative decrease of an
// accepted step, the gradient and parameter tolerances.
constexpr double kInitialRadius = 1e4, kMaxRadius = 1e16;
constexpr double kMinDiagonal = 1e-6, kMaxDiagonal = 1e32;
constexpr double kMinRelativeDecrease = 1e-3;
constexpr double kGradientTolerance = 1e-10, kParameterTolerance = 1e-8;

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
  const std::less<const double*> before;
  for (size_t k = 0; k < blocks.size(); ++k) {
    // Compared before subtracting: a pointer elsewhere is refused, not measured.
    if (sizes[k] != 3 || before(blocks[k], x_) || !before(blocks[k], x_ + n_)) return false;
    const long column = blocks[k] - x_;
    if (column % 3 != 0 || column + 3 > n_) return false;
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

bool DenseLeastSquares::Linearize(double* cost) {
  if (!Evaluate(true, cost)) return false;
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
  return true;
}

int DenseLeastSquares::Solve(int max_iterations, double function_tolerance) {
  double cost = 0;
  if (!Linearize(&cost) || gradient_.lpNorm<Eigen::Infinity>() <= kGradientTolerance) return 0;
  Eigen::Map<Eigen::VectorXd> x(x_, n_);
  double radius = kInitialRadius, decrease_factor = 2;
  const auto shrink = [&] {
    radius /= decrease_factor;
    decrease_factor *= 2;
  };
  int accepted = 0;
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    // (J^T J + D^2 / radius) step = -J^T r, D^2 the clamped column norms.
    diagonal_ = normal_.diagonal().cwiseMax(kMinDiagonal).cwiseMin(kMaxDiagonal) / radius;
    normal_.diagonal() += diagonal_;
    llt_.compute(normal_);
    normal_.diagonal() -= diagonal_;
    if (llt_.info() != Eigen::Success) {
      shrink();
      continue;
    }
    step_ = -gradient_;
    llt_.solveInPlace(step_);
    // What the linear model promises, of J alone (the damping left out).
    product_.noalias() = normal_ * step_;
    const double model = -(gradient_.dot(step_) + 0.5 * step_.dot(product_));
    start_ = x;
    x += step_;
    double after = 0;
    const bool valid = model > 0 && Evaluate(false, &after) && std::isfinite(after);
    if (!valid) {
      x = start_;
      shrink();
      continue;
    }
    // Ceres stops at either tolerance without taking the step.
    const bool tiny_step =
        step_.norm() <= kParameterTolerance * (start_.norm() + kParameterTolerance);
    if (tiny_step || std::abs(cost - after) <= function_tolerance * cost) {
      x = start_;
      break;
    }
    const double quality = (cost - after) / model;
    if (!(quality > kMinRelativeDecrease)) {
      x = start_;
      shrink();
      continue;
    }
    ++accepted;
    radius =
        std::min(kMaxRadius, radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * quality - 1.0, 3)));
    decrease_factor = 2;
    // The next step needs the Jacobian here; after the last one nothing does.
    if (iteration + 1 == max_iterations) break;
    if (!Linearize(&cost) || gradient_.lpNorm<Eigen::Infinity>() <= kGradientTolerance) break;
  }
  return accepted;
}

}  // namespace posewatch
