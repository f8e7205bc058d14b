#pragma once
// The energy's solver: Levenberg-Marquardt over a fixed set of Ceres cost
// functions and one contiguous parameter vector, with dense normal
// equations sized once. It takes the steps Ceres' LM takes (dense normal
// Cholesky, jacobi scaling off, default trust-region options), but
// allocates nothing per solve: a person's problem has the same shape every
// frame, so Ceres' per-solve program and buffers are waste.

#include <memory>
#include <vector>

#include <ceres/cost_function.h>
#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace posewatch {

class DenseLeastSquares {
 public:
  // PARAMETERS: SIZE values, in blocks of 3 (the joints' rotation vectors);
  // every block a residual depends on lies inside.
  DenseLeastSquares(double* parameters, int size);

  // Takes COST; BLOCKS point into the parameters, one per cost parameter
  // block, each of 3. False (COST freed) when they do not.
  bool AddResidualBlock(ceres::CostFunction* cost, std::vector<double*> blocks);

  // Up to MAX_ITERATIONS Levenberg-Marquardt iterations from the current
  // parameters, as Ceres' trust-region minimiser runs them with its default
  // options (a rejected step shrinks the region and counts as an iteration;
  // a step within FUNCTION_TOLERANCE of the cost, relative, or below the
  // parameter tolerance ends the solve untaken). Returns the steps taken.
  int Solve(int max_iterations, double function_tolerance);

  // 1/2 |r|^2 at the current parameters.
  double Cost();

 private:
  struct Block {
    std::unique_ptr<ceres::CostFunction> cost;
    std::vector<const double*> params;  // as Evaluate takes them
    std::vector<int> columns;           // first parameter of each block
    std::vector<double*> jacobians;     // into jacobian, per block
    Eigen::VectorXd residuals;
    std::vector<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>> jacobian;
  };
  bool Evaluate(bool with_jacobians, double* cost);
  // Evaluates with Jacobians and forms J^T J and J^T r.
  bool Linearize(double* cost);

  double* x_;
  int n_;
  std::vector<Block> blocks_;
  Eigen::MatrixXd normal_;  // J^T J
  Eigen::VectorXd gradient_, step_, start_, diagonal_, product_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

}  // namespace posewatch
