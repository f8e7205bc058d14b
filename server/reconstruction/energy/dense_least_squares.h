#pragma once
// The energy's solver: Levenberg-Marquardt steps over a fixed set of Ceres
// cost functions and one contiguous parameter vector, with dense normal
// equations sized once. It takes the step Ceres' LM takes from the same
// point (jacobi scaling off, the initial trust region), and accepts it the
// same way, but allocates nothing per step: a person's problem has the same
// shape every frame, so Ceres' per-solve program and buffers are waste.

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

  // One step from the current parameters, kept when it lowers the cost as
  // much as Ceres asks of a step (else the parameters stay). Returns the
  // relative decrease of the cost, 0 when the step was not kept.
  double Step();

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

  double* x_;
  int n_;
  std::vector<Block> blocks_;
  Eigen::MatrixXd normal_;  // J^T J
  Eigen::VectorXd gradient_, step_, start_, diagonal_, product_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

}  // namespace posewatch
