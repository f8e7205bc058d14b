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
  std::array<double, 6> x{};
  const double zero[3] = {0, 0, 0};
  const double hand_target[3] = {0.1, 0.45, 0.2};
  const double hand_weight = 40, pose_weight = 0.5;
  const double pose_targets[2][3] = {{0.1, 0, 0}, {0, 0.2, -0.1}};

  template <class Add>
  void Build(Add&& add) {
    std::vector<double*> joint_blocks = {&x[0], &x[3]};
    const Chain chain = {{0, &rest[0], {0.3, 0, 0}, -1}, {1, &rest[1], {0.25, 0, 0}, -1}};
    std::vector<double*> blocks;
    add(PositionTerm::Create(chain, {{zero, hand_target, &hand_weight}}, joint_blocks, &blocks),
        blocks);
    for (int j = 0; j < 2; ++j) {
      add(PoseTerm::Create(pose_targets[j], &pose_weight), std::vector<double*>{&x[3 * j]});
    }
  }
};

// Ours and Ceres' from the same start, for 1 to 5 iterations.
template <class Problem>
void ExpectSameAsCeres(int iterations) {
  Problem ours, theirs;
  DenseLeastSquares solver(ours.x.data(), static_cast<int>(ours.x.size()));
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
  options.max_num_iterations = iterations;
  options.function_tolerance = 1e-5;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const int taken = solver.Solve(iterations, 1e-5);
  // Ceres counts its starting point as a successful step.
  EXPECT_EQ(taken + 1, summary.num_successful_steps) << iterations << " iterations";
  for (size_t i = 0; i < ours.x.size(); ++i) {
    EXPECT_NEAR(ours.x[i], theirs.x[i], 1e-9) << iterations << " iterations, parameter " << i;
  }
  EXPECT_NEAR(solver.Cost(), summary.final_cost, 1e-12);
}

TEST(DenseLeastSquares, TakesTheStepsCeresTakes) {
  for (int iterations : {1, 2, 3, 5}) ExpectSameAsCeres<ArmProblem>(iterations);
}

// A block that does not belong to the parameters is refused, not written through.
TEST(DenseLeastSquares, RefusesBlocksOutsideItsParameters) {
  ArmProblem arm;
  DenseLeastSquares solver(arm.x.data(), 3);  // the root's block only
  std::vector<bool> accepted;
  arm.Build([&](ceres::CostFunction* c, const std::vector<double*>& b) {
    accepted.push_back(solver.AddResidualBlock(c, b));
  });
  EXPECT_EQ(accepted, (std::vector<bool>{false, true, false}));
}

// A residual that only grows along the Gauss-Newton step: every step is
// rejected, the region shrinks, and the parameters stay.
struct Bump : ceres::SizedCostFunction<1, 3> {
  bool Evaluate(double const* const* p, double* r, double** j) const override {
    const double x = p[0][0];
    r[0] = x < 0.5 ? 1 - x : 10 + x;  // GN from 0 jumps to about 1, where it is worse
    if (j != nullptr && j[0] != nullptr) {
      j[0][0] = x < 0.5 ? -1 : 1;
      j[0][1] = j[0][2] = 0;
    }
    return true;
  }
};

struct BumpProblem {
  std::array<double, 3> x{};
  template <class Add>
  void Build(Add&& add) {
    add(new Bump, std::vector<double*>{x.data()});
  }
};

TEST(DenseLeastSquares, AStepThatRaisesTheCostIsNotKept) {
  for (int iterations : {1, 3}) ExpectSameAsCeres<BumpProblem>(iterations);
  BumpProblem bump;
  DenseLeastSquares solver(bump.x.data(), 3);
  bump.Build([&](ceres::CostFunction* c, const std::vector<double*>& b) {
    ASSERT_TRUE(solver.AddResidualBlock(c, b));
  });
  EXPECT_EQ(solver.Solve(3, 1e-5), 0);
  EXPECT_EQ(bump.x[0], 0);
}

}  // namespace
}  // namespace posewatch
