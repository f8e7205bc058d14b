#include "server/reconstruction/energy/energy_terms.h"

#include <array>
#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "common/math/rotation.h"

namespace posewatch {
namespace {

// Autodiff Jacobians against central differences at the given point.
void ExpectGradientsMatch(const ceres::CostFunction& cost, std::vector<double*> blocks) {
  const int m = cost.num_residuals();
  const std::vector<int32_t>& sizes = cost.parameter_block_sizes();
  std::vector<std::vector<double>> jac(sizes.size());
  std::vector<double*> jac_ptr;
  for (size_t b = 0; b < sizes.size(); ++b) {
    jac[b].resize(static_cast<size_t>(m) * sizes[b]);
    jac_ptr.push_back(jac[b].data());
  }
  std::vector<double> r(m), rp(m), rm(m);
  ASSERT_TRUE(cost.Evaluate(blocks.data(), r.data(), jac_ptr.data()));
  constexpr double h = 1e-6;
  for (size_t b = 0; b < sizes.size(); ++b) {
    for (int p = 0; p < sizes[b]; ++p) {
      const double keep = blocks[b][p];
      blocks[b][p] = keep + h;
      ASSERT_TRUE(cost.Evaluate(blocks.data(), rp.data(), nullptr));
      blocks[b][p] = keep - h;
      ASSERT_TRUE(cost.Evaluate(blocks.data(), rm.data(), nullptr));
      blocks[b][p] = keep;
      for (int i = 0; i < m; ++i) {
        EXPECT_NEAR(jac[b][static_cast<size_t>(i) * sizes[b] + p], (rp[i] - rm[i]) / (2 * h), 1e-6)
            << "block " << b << " parameter " << p << " residual " << i;
      }
    }
  }
}

TEST(PoseTerm, ValueAndGradient) {
  const double target[3] = {0.1, -0.2, 0.3};
  const double weight = 4.0;
  std::unique_ptr<ceres::CostFunction> cost(PoseTerm::Create(target, &weight));
  double delta[3] = {0.2, 0.0, -0.1};
  double* blocks[] = {delta};
  double r[3];
  ASSERT_TRUE(cost->Evaluate(blocks, r, nullptr));
  // sqrt(u) (delta - target)
  EXPECT_DOUBLE_EQ(r[0], 2.0 * (0.2 - 0.1));
  EXPECT_DOUBLE_EQ(r[1], 2.0 * (0.0 + 0.2));
  EXPECT_DOUBLE_EQ(r[2], 2.0 * (-0.1 - 0.3));
  ExpectGradientsMatch(*cost, {delta});
}

// Root -> elbow -> hand: 0.3 m then 0.25 m along x.
struct Arm {
  glm::dquat rest[2] = {glm::angleAxis(0.3, glm::dvec3(0, 0, 1)),
                        glm::angleAxis(-0.5, glm::dvec3(0, 1, 0))};
  double root[3] = {0, 0, 0.1}, elbow[3] = {0.2, -0.1, 0};
  std::vector<double*> joint_blocks = {root, elbow};
  Chain chain = {{0, &rest[0], {0.3, 0, 0}, -1}, {1, &rest[1], {0.25, 0, 0}, -1}};
  // Root .. the elbow joint's own frame, where the orientation terms look.
  Chain elbow_site = {{0, &rest[0], {0.3, 0, 0}, -1}, {1, &rest[1], {0, 0, 0}, -1}};

  glm::dquat Root() const { return rest[0] * ExpMap({root[0], root[1], root[2]}); }
  glm::dquat ElbowLocal() const { return rest[1] * ExpMap({elbow[0], elbow[1], elbow[2]}); }
  glm::dvec3 Hand() const {
    return Root() * glm::dvec3(0.3, 0, 0) + Root() * ElbowLocal() * glm::dvec3(0.25, 0, 0);
  }
};

TEST(PositionTerm, ValueIsForwardKinematicsForEveryPartAndGradientMatches) {
  Arm arm;
  const double offset[3] = {0.01, 0.02, 0.03}, zero[3] = {0, 0, 0};
  const double targets[2][3] = {{0.4, 0.1, -0.2}, {-0.1, 0.0, 0.3}};
  const double weights[2] = {9.0, 0.25};
  std::vector<double*> blocks;
  std::unique_ptr<ceres::CostFunction> cost(PositionTerm::Create(
      arm.chain, {{offset, targets[0], &weights[0]}, {zero, targets[1], &weights[1]}},
      arm.joint_blocks, &blocks));
  ASSERT_EQ(blocks.size(), 2u);
  ASSERT_EQ(cost->num_residuals(), 6);
  double r[6];
  ASSERT_TRUE(cost->Evaluate(blocks.data(), r, nullptr));
  const glm::dvec3 hand = arm.Hand();
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(r[k], 3.0 * (hand[k] + offset[k] - targets[0][k]), 1e-12);
    EXPECT_NEAR(r[3 + k], 0.5 * (hand[k] - targets[1][k]), 1e-12);
  }
  ExpectGradientsMatch(*cost, blocks);
  // At zero, where every solve starts (the series branch of the Jacobian).
  for (double* b : arm.joint_blocks) b[0] = b[1] = b[2] = 0;
  ExpectGradientsMatch(*cost, blocks);
}

TEST(PositionTerm, AChainOfAnyDepthIsEvaluated) {
  // 100 links of 1 cm, every other one optimised: a deep skeleton is not refused.
  std::vector<glm::dquat> rest(100, glm::angleAxis(0.05, glm::dvec3(0, 0, 1)));
  std::vector<std::array<double, 3>> deltas(100, {0.01, -0.02, 0.03});
  std::vector<double*> joint_blocks(100, nullptr);
  Chain chain;
  for (int j = 0; j < 100; ++j) {
    if (j % 2 == 0) joint_blocks[j] = deltas[j].data();
    chain.push_back({j, &rest[j], {0.01, 0, 0}, -1});
  }
  const double zero[3] = {0, 0, 0}, target[3] = {0.5, 0.2, 0}, weight = 1;
  std::vector<double*> blocks;
  std::unique_ptr<ceres::CostFunction> cost(
      PositionTerm::Create(chain, {{zero, target, &weight}}, joint_blocks, &blocks));
  ASSERT_EQ(blocks.size(), 50u);
  ExpectGradientsMatch(*cost, blocks);
}

// J^T J and J^T r of COST at its blocks, added to JTJ (n x n) and JTR (n).
void AddNormalEquations(const ceres::CostFunction& cost, const std::vector<double*>& blocks,
                        std::vector<double>* jtj, std::vector<double>* jtr) {
  const int m = cost.num_residuals();
  const size_t n = 3 * blocks.size();
  std::vector<std::vector<double>> jac(blocks.size(), std::vector<double>(3 * m));
  std::vector<double*> jac_ptr;
  for (auto& j : jac) jac_ptr.push_back(j.data());
  std::vector<double> r(m);
  ASSERT_TRUE(cost.Evaluate(blocks.data(), r.data(), jac_ptr.data()));
  const auto J = [&](int row, size_t col) { return jac[col / 3][row * 3 + col % 3]; };
  for (int row = 0; row < m; ++row) {
    for (size_t a = 0; a < n; ++a) {
      (*jtr)[a] += J(row, a) * r[row];
      for (size_t b = 0; b < n; ++b) (*jtj)[a * n + b] += J(row, a) * J(row, b);
    }
  }
}

TEST(PooledTargets, OneTermGivesTheNormalEquationsOfOneTermPerCandidate) {
  Arm arm;
  const double offset[3] = {0.01, -0.02, 0.0};
  const double targets[3][3] = {{0.4, 0.1, -0.2}, {0.5, 0.0, -0.1}, {0.3, 0.3, 0.0}};
  const double weights[3] = {2.0, 0.5, 7.0};
  PooledTargets pooled(2);  // the term is the second
  pooled.Clear();
  std::vector<double> jtj_each(36, 0.0), jtr_each(6, 0.0);
  std::vector<double*> blocks;
  for (int i = 0; i < 3; ++i) {
    pooled.Add(1, weights[i], targets[i]);
    std::unique_ptr<ceres::CostFunction> each(PositionTerm::Create(
        arm.chain, {{offset, targets[i], &weights[i]}}, arm.joint_blocks, &blocks));
    AddNormalEquations(*each, blocks, &jtj_each, &jtr_each);
  }
  pooled.Finish();
  EXPECT_DOUBLE_EQ(*pooled.weight(1), 9.5);
  EXPECT_DOUBLE_EQ(*pooled.weight(0), 0.0);
  std::unique_ptr<ceres::CostFunction> one(PositionTerm::Create(
      arm.chain, {{offset, pooled.target(1), pooled.weight(1)}}, arm.joint_blocks, &blocks));
  std::vector<double> jtj(36, 0.0), jtr(6, 0.0);
  AddNormalEquations(*one, blocks, &jtj, &jtr);
  for (size_t k = 0; k < jtj.size(); ++k) EXPECT_NEAR(jtj[k], jtj_each[k], 1e-12) << k;
  for (size_t k = 0; k < jtr.size(); ++k) EXPECT_NEAR(jtr[k], jtr_each[k], 1e-12) << k;
}

TEST(OrientationTerm, ZeroWhenMeasuredMatchesAndGradientMatches) {
  Arm arm;
  // The reference is the root, the site the elbow joint's own frame.
  const Chain reference = {{0, &arm.rest[0], {0, 0, 0}, -1}};
  const glm::dquat relative = arm.ElbowLocal();
  double measured[4] = {relative.w, relative.x, relative.y, relative.z};
  const double weight = 1.0;
  std::vector<double*> blocks;
  std::unique_ptr<ceres::CostFunction> cost(OrientationTerm::Create(
      reference, arm.elbow_site, measured, &weight, arm.joint_blocks, &blocks));
  double r[3];
  ASSERT_TRUE(cost->Evaluate(blocks.data(), r, nullptr));
  for (double x : r) EXPECT_NEAR(x, 0, 1e-9);
  // Off by 0.2 rad about x: the residual is that rotation vector.
  const glm::dquat off = relative * glm::angleAxis(0.2, glm::dvec3(1, 0, 0));
  measured[0] = off.w, measured[1] = off.x, measured[2] = off.y, measured[3] = off.z;
  ASSERT_TRUE(cost->Evaluate(blocks.data(), r, nullptr));
  EXPECT_NEAR(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 0.2, 1e-9);
  ExpectGradientsMatch(*cost, blocks);
}

TEST(TiltTerm, IsUpInTheSiteFrameAgainstTheMeasuredAndGradientMatches) {
  Arm arm;
  const double up[3] = {0, 1, 0};
  const glm::dvec3 local = glm::inverse(arm.Root() * arm.ElbowLocal()) * glm::dvec3(0, 1, 0);
  double measured[3] = {local.x, local.y, local.z};
  const double weight = 4.0;
  std::vector<double*> blocks;
  std::unique_ptr<ceres::CostFunction> cost(
      TiltTerm::Create(arm.elbow_site, up, measured, &weight, arm.joint_blocks, &blocks));
  double r[3];
  ASSERT_TRUE(cost->Evaluate(blocks.data(), r, nullptr));
  for (double x : r) EXPECT_NEAR(x, 0, 1e-12);
  // The whole arm turned about up: still zero, the term sees tilt only.
  const glm::dquat rest = arm.rest[0];
  arm.rest[0] = glm::angleAxis(1.2, glm::dvec3(0, 1, 0)) * rest;
  ASSERT_TRUE(cost->Evaluate(blocks.data(), r, nullptr));
  for (double x : r) EXPECT_NEAR(x, 0, 1e-12);
  // Tipped about a horizontal axis instead: no longer zero.
  arm.rest[0] = glm::angleAxis(0.3, glm::dvec3(1, 0, 0)) * rest;
  ASSERT_TRUE(cost->Evaluate(blocks.data(), r, nullptr));
  EXPECT_GT(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 0.1);
  arm.rest[0] = rest;
  // Measured 0.3 rad off: the residual is 2 sin(0.15) long, times sqrt(weight).
  const glm::dvec3 across = glm::normalize(glm::cross(local, glm::dvec3(1, 0, 0)));
  const glm::dvec3 off = glm::angleAxis(0.3, across) * local;
  measured[0] = off.x, measured[1] = off.y, measured[2] = off.z;
  ASSERT_TRUE(cost->Evaluate(blocks.data(), r, nullptr));
  EXPECT_NEAR(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 2.0 * 2 * std::sin(0.15), 1e-9);
  ExpectGradientsMatch(*cost, blocks);
}

TEST(KernelWeight, MatchesTheSquareRootKernelsGradient) {
  // d/dx (w sqrt x) = d/dx (u x^2) at x0.
  for (double x0 : {0.05, 0.3, 2.0}) {
    const double w = 1.7;
    const double u = KernelWeight(w, x0, 0.01);
    EXPECT_NEAR(2 * u * x0, w / (2 * std::sqrt(x0)), 1e-12);
  }
  // Below the floor the weight stops growing.
  EXPECT_DOUBLE_EQ(KernelWeight(1.0, 1e-9, 0.01), KernelWeight(1.0, 0.01, 0.01));
}

}  // namespace
}  // namespace posewatch
