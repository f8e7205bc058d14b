#pragma once
// The energy of thesis eqs. (2)-(10), one Ceres cost function per term, plus
// a control term on the remotes' orientations (with acc+ori). A term sums
// over the candidates i: u_i |x - t_i|^2. The thesis' kernel w_i sqrt(|d_i|)
// is concave, which Gauss-Newton steps cannot follow (every step is
// rejected), so it is minimised by reweighting: u_i = w_i / (4 |d_i0|^(3/2)),
// d_i0 the term at the starting pose, gives the kernel's value and gradient
// there (see KernelWeight). The u_i are fixed during a solve, so the sum is
// U |x - t|^2 plus a constant, with U the sum of the u_i and t their
// weighted mean of the targets (PooledTargets): one residual of 3 per term
// instead of 3 per candidate, the same Gauss-Newton step. (Without the
// constant the cost is smaller, so with more than one iteration Ceres'
// relative function tolerance, which DenseLeastSquares applies as Ceres
// does, may stop at another iteration.) Targets and weights live outside the functors and
// change every frame; the problem is built once.

#include <vector>

#include <ceres/ceres.h>

#include "server/reconstruction/energy/chain_kinematics.h"

namespace posewatch {

// The least-squares weight u that makes u |d|^2 match w sqrt(|d|) in
// gradient at |d| = LENGTH (not below FLOOR, so exact matches do not weigh
// without bound).
double KernelWeight(double w, double length, double floor);

// The candidates' targets of N terms pooled, term by term: Add every
// candidate, then Finish. Sized once; the terms point into it.
class PooledTargets {
 public:
  PooledTargets() = default;
  explicit PooledTargets(size_t terms) : target_(3 * terms, 0.0), weight_(terms, 0.0) {}
  void Clear();
  void Add(size_t term, double weight, const double* target);
  void Finish();  // targets become the weighted means
  const double* target(size_t term) const { return &target_[3 * term]; }
  const double* weight(size_t term) const { return &weight_[term]; }

 private:
  std::vector<double> target_, weight_;
};

// Eq. (5): a joint's rotation against the candidates', in the tangent space
// of the pose being refined: d = delta - target, the target pooled from the
// candidates' Log(rest^-1 q_i). Linear, so its Jacobian is sqrt(weight) I.
class PoseTerm : public ceres::SizedCostFunction<3, 3> {
 public:
  static ceres::CostFunction* Create(const double* target, const double* weight);
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override;

 private:
  PoseTerm(const double* target, const double* weight) : target_(target), weight_(weight) {}
  const double* target_;  // 3
  const double* weight_;
};

// Eqs. (7), (8) and (10): a joint's root-frame position x (metres), as
// d = x + offset - target, the target pooled from the candidates':
//   motion prior (7):  offset 0, target x^t + v_i dt + a_i dt^2 / 2
//   smoothness (8):    offset -2 x^t + x^(t-1), target a_i dt^2 (time in
//                      frames, as OLNG counts it; in seconds the 1/dt^2 gain
//                      turns the term into a feedback loop on the last two
//                      poses that diverges with the thesis weights)
//   control (10):      offset 0, target x^t + v_i dt + a_hat dt^2 / 2
// One term holds every part on its joint (3 residuals each), so the chain's
// kinematics is computed once for all of them. Its Jacobian is analytic
// (the terms are most of the solve, and a jet per parameter block repeats
// the whole chain): moving link m's block by d turns the rest of the chain
// about the link's joint P_m, dx = (R_m Jr(delta_m) d) x (x - P_m), with R_m
// the link's global rotation and Jr the right Jacobian of the rotation
// vector's exponential.
class PositionTerm : public ceres::CostFunction {
 public:
  struct Part {
    const double* offset;  // 3
    const double* target;  // 3
    const double* weight;
  };
  // JOINT_BLOCKS: the parameter block of each optimised joint, by joint
  // index; BLOCKS gets the blocks the term depends on, for AddResidualBlock.
  static ceres::CostFunction* Create(const Chain& chain, std::vector<Part> parts,
                                     const std::vector<double*>& joint_blocks,
                                     std::vector<double*>* blocks);
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override;

 private:
  PositionTerm(Chain chain, std::vector<Part> parts, int blocks);
  Chain chain_;  // bound to the term's blocks
  std::vector<Part> parts_;
};

// A remote's orientation relative to the reference remote (the chest) as
// measured, against the pose's: d = Log(measured^-1 (R_ref^-1 R_site)).
// Analytic Jacobian: a link's step w turns the site's frame, or the
// reference's (the opposite way), so err by Exp(+-R_site^-1 w) on the right;
// links the two chains share cancel. d moves by Jr^-1(d) times that.
class OrientationTerm : public ceres::CostFunction {
 public:
  // MEASURED: 4 (w, x, y, z).
  static ceres::CostFunction* Create(const Chain& reference, const Chain& site,
                                     const double* measured, const double* weight,
                                     const std::vector<double*>& joint_blocks,
                                     std::vector<double*>* blocks);
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override;

 private:
  OrientationTerm(Chain reference, Chain site, const double* measured, const double* weight,
                  int blocks);
  Chain reference_, site_;  // bound to one list of blocks
  const double* measured_;
  const double* weight_;
};

// A remote's tilt: the up direction in its own frame as measured (the
// orientation filter keeps it on gravity, so it does not drift) against the
// pose's: d = R_site^-1 up - measured. Up is the same in the world and the
// heading frame, so the term needs no heading and holds the trunk's lean,
// which the relative orientations cannot see. Analytic Jacobian, like the
// position terms': a link's step w turns the site, so up in its frame by -w.
class TiltTerm : public ceres::CostFunction {
 public:
  // SITE: root .. site; UP: world up (3); MEASURED: up in the remote's frame (3).
  static ceres::CostFunction* Create(const Chain& site, const double* up, const double* measured,
                                     const double* weight, const std::vector<double*>& joint_blocks,
                                     std::vector<double*>* blocks);
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override;

 private:
  TiltTerm(Chain site, const double* up, const double* measured, const double* weight, int blocks);
  Chain site_;  // bound
  const double* up_;
  const double* measured_;
  const double* weight_;
};

}  // namespace posewatch
