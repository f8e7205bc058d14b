#include "server/reconstruction/energy/dense_least_squares.h"

#include <array>

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include "common/math/rotation.h"
#include "server/reconstruction/energy/energy_terms.h"

namespace posewatch {
namespace {

// Root -> elbow -> hand, the hand pulled to a target and each joint held to
// its own: the shape of the energy, small. The same terms go to Ceres'
// Levenberg-Marquardt (the solver this one stands in for) and to ours.
struct ArmProblem {
  glm::dquat rest[2] = {glm::angleAxis(0.3, glm::dvec3(0, 0, 1)),
                        glm::angleAxis(-0.5, glm::dvec3(0, 1, 0))};
  std::array<double, 6> delta{};
  const double zero[3] = {0, 0, 0};
  const double hand_target[3] = {0.1, 0.45, 0.2};
  const double hand_weight = 40, pose_weight = 0.5;
  const double pose_targets[2][3] = {{0.1, 0, 0}, {0, 0.2, -0.1}};

  template <class Add>
  void Build(Add&& add) {
    std::vector<double*> joint_blocks = {&delta[0], &delta[3]};
    const Chain chain = {{0, &rest[0], {0.3, 0, 0}, -1}, {1, &rest[1], {0.25, 0, 0}, -1}};
    std::vector<double*> blocks;
    add(PositionTerm::Create(chain, {{zero, hand_target, &hand_weight}}, joint_blocks, &blocks),
        blocks);
    for (int j = 0; j < 2; ++j) {
      add(PoseTerm::Create(pose_targets[j], &pose_weight), std::vector<double*>{&delta[3 * j]});
    }
  }
};

TEST(DenseLeastSquares, TakesTheStepCeresTakes) {
  ArmProblem ours, theirs;
  DenseLeastSquares solver(ours.delta.data(), 6);
  ours.Build([&](ceres::CostFunction* c, const std::vector<double*>& b) {
    ASSERT_TRUE(solver.AddResidualBlock(c, b));
  });
  ceres::Problem problem;
  theirs.Build([&](ceres::CostFunction* c, const std::vector<double*>& b) {
    problem.AddResidualBlock(c, nullptr, b);
  });
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  options.jacobi_scaling = false;
  options.logging_type = ceres::SILENT;
  const double before = solver.Cost();
  for (int iterations = 1; iterations <= 3; ++iterations) {
    options.max_num_iterations = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    const double decrease = solver.Step();
    EXPECT_GT(decrease, 0);
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(ours.delta[i], theirs.delta[i], 1e-9) << i;
    EXPECT_NEAR(solver.Cost(), summary.final_cost, 1e-12);
  }
  EXPECT_LT(solver.Cost(), 0.5 * before);
}

// A block that does not belong to the parameters is refused, not written through.
TEST(DenseLeastSquares, RefusesBlocksOutsideItsParameters) {
  ArmProblem arm;
  DenseLeastSquares solver(arm.delta.data(), 3);  // the root's block only
  std::vector<bool> accepted;
  arm.Build([&](ceres::CostFunction* c, const std::vector<double*>& b) {
    accepted.push_back(solver.AddResidualBlock(c, b));
  });
  EXPECT_EQ(accepted, (std::vector<bool>{false, true, false}));
}

// A residual that only grows along the Gauss-Newton step: the step is not kept.
struct Bump : ceres::SizedCostFunction<1, 3> {
  bool Evaluate(double const* const* p, double* r, double** j) const override {
    const double x = p[0][0];
    r[0] = x < 0.5 ? 1 - x : 10 + x;  // GN from 0 jumps to 1, where it is worse
    if (j != nullptr && j[0] != nullptr) {
      j[0][0] = x < 0.5 ? -1 : 1;
      j[0][1] = j[0][2] = 0;
    }
    return true;
  }
};

TEST(DenseLeastSquares, AStepThatRaisesTheCostIsNotKept) {
  double x[3] = {0, 0, 0};
  DenseLeastSquares solver(x, 3);
  ASSERT_TRUE(solver.AddResidualBlock(new Bump, {x}));
  EXPECT_EQ(solver.Step(), 0);
  EXPECT_EQ(x[0], 0);
}

}  // namespace
}  // namespace posewatch
