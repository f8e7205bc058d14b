#include "server/reconstruction/energy/pose_optimizer.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include "common/math/rotation.h"
#include "common/sensors/wiimote_constants.h"
#include "common/skeleton/forward_kinematics.h"

namespace posewatch {
PoseOptimizer::PoseOptimizer(const MotionDatabase& db, int candidates, bool orientation,
                             const EnergyWeights& weights, int iterations)
    : db_(db), w_(weights), orientation_(orientation), candidates_(candidates) {
  const Skeleton& s = db.skeleton;
  const int J = db.joint_count();
  const double unit = db.mapping.metres_per_unit;
  const std::vector<SensorSite>& sites = db.layout.sensors.sites;

  rest_.assign(J, glm::dquat(1, 0, 0, 0));  // the chains point into it
  for (int j : db.joints.evaluation_joints) {
    targets_.push_back({j, glm::dvec3(0.0)});
    target_eval_.push_back(static_cast<int>(target_eval_.size()));
  }
  // A remote at an evaluation joint shares its target; one elsewhere on its
  // segment is a target of its own.
  for (SensorSite site : sites) {
    const Target target{db.joints.sites[static_cast<int>(site)],
                        db.joints.site_offsets[static_cast<int>(site)]};
    auto it = std::find_if(targets_.begin(), targets_.end(), [&](const Target& t) {
      return t.joint == target.joint && t.offset == target.offset;
    });
    if (it == targets_.end()) {
      targets_.push_back(target);
      target_eval_.push_back(-1);
      it = targets_.end() - 1;
    }
    site_target_.push_back(static_cast<int>(it - targets_.begin()));
    if (site == SensorSite::kChest) reference_site_ = static_cast<int>(site_target_.size()) - 1;
  }
  if (reference_site_ < 0) reference_site_ = 0;

  const auto path_to = [&](int joint) {  // root first
    std::vector<int> path;
    for (int j = joint; j >= 0; j = s.joints[j].parent) path.push_back(j);
    std::reverse(path.begin(), path.end());
    return path;
  };
  // A joint's position turns with the joints above it; a point off a joint
  // with that joint too.
  for (const Target& t : targets_) {
    const bool at_joint = t.offset == glm::dvec3(0.0);
    std::vector<int> path = path_to(t.joint);
    if (at_joint) path.pop_back();
    Chain chain;
    for (size_t k = 0; k < path.size(); ++k) {
      const glm::dvec3 next = k + 1 < path.size() ? s.joints[path[k + 1]].offset
                              : at_joint          ? s.joints[t.joint].offset
                                                  : t.offset;
      chain.push_back({path[k], &rest_[path[k]], next * unit, -1});
    }
    chains_.push_back(chain);
  }

  // Optimised: every joint a target turns with, and the remotes' own joints
  // when their orientation counts.
  std::vector<bool> active(J, false);
  for (const Chain& chain : chains_) {
    for (const ChainLink& link : chain) active[link.joint] = true;
  }
  if (orientation_) {
    for (SensorSite site : sites) active[db.joints.sites[static_cast<int>(site)]] = true;
  }
  for (int j = 0; j < J; ++j) {
    if (active[j]) active_.push_back(j);
  }
  delta_.assign(3 * active_.size(), 0.0);
  joint_blocks_.assign(J, nullptr);
  for (size_t a = 0; a < active_.size(); ++a) joint_blocks_[active_[a]] = &delta_[3 * a];

  for (SensorSite site : sites) {
    const std::vector<int> path = path_to(db.joints.sites[static_cast<int>(site)]);
    Chain chain;
    for (size_t k = 0; k < path.size(); ++k) {
      const glm::dvec3 next =
          k + 1 < path.size() ? s.joints[path[k + 1]].offset * unit : glm::dvec3(0.0);
      chain.push_back({path[k], &rest_[path[k]], next, -1});
    }
    site_chains_.push_back(chain);
  }

  const size_t A = active_.size(), E = db.joints.evaluation_joints.size(), S = sites.size();
  pose_ = PooledTargets(A);
  motion_ = PooledTargets(E);
  smooth_ = PooledTargets(E);
  smooth_offset_.assign(E * 3, 0.0);
  control_ = PooledTargets(S);
  orient_measured_.assign(S * 4, 0.0);
  orient_weight_.assign(S, 0.0);
  for (size_t k = 0; k < S; ++k) {
    if (orientation_ || (sites[k] == SensorSite::kChest && db.layout.sensors.chest_orientation)) {
      tilt_sites_.push_back(static_cast<int>(k));
    }
  }
  up_ = {db.mapping.up.x, db.mapping.up.y, db.mapping.up.z};
  tilt_measured_.assign(S * 3, 0.0);
  tilt_weight_.assign(S, 0.0);
  zero_.assign(3, 0.0);
  x1_.assign(targets_.size(), glm::dvec3(0.0));
  x2_ = x0_ = x1_;
  site_rot_.assign(S, glm::dquat(1, 0, 0, 0));
  site_rot0_ = site_rot_;
  fk_pos_.resize(J);
  fk_rot_.resize(J);
  fk_trans_.resize(J);
  for (int j = 0; j < J; ++j) fk_trans_[j] = s.joints[j].offset;
  fk_trans_[0] = glm::dvec3(0.0);

  solver_ = std::make_unique<DenseLeastSquares>(delta_.data(), static_cast<int>(delta_.size()));
  std::vector<double*> blocks;
  for (size_t a = 0; a < A; ++a) {
    Add(PoseTerm::Create(pose_.target(a), pose_.weight(a)), {&delta_[3 * a]});
  }
  // Per target: the motion and smoothness priors of an evaluation joint, the
  // control term of each remote there.
  for (size_t t = 0; t < targets_.size(); ++t) {
    if (chains_[t].empty()) continue;  // the root: always at the origin
    std::vector<PositionTerm::Part> parts;
    if (const int e = target_eval_[t]; e >= 0) {
      parts.push_back({zero_.data(), motion_.target(e), motion_.weight(e)});
      parts.push_back({&smooth_offset_[e * 3], smooth_.target(e), smooth_.weight(e)});
    }
    for (size_t k = 0; k < S; ++k) {
      if (site_target_[k] == static_cast<int>(t)) {
        parts.push_back({zero_.data(), control_.target(k), control_.weight(k)});
      }
    }
    if (parts.empty()) continue;
    Add(PositionTerm::Create(chains_[t], std::move(parts), joint_blocks_, &blocks), blocks);
  }
  if (orientation_) {
    for (size_t k = 0; k < S; ++k) {
      if (static_cast<int>(k) == reference_site_) continue;
      Add(OrientationTerm::Create(site_chains_[reference_site_], site_chains_[k],
                                  &orient_measured_[k * 4], &orient_weight_[k], joint_blocks_,
                                  &blocks),
          blocks);
    }
  }
  for (int k : tilt_sites_) {
    Add(TiltTerm::Create(site_chains_[k], up_.data(), &tilt_measured_[k * 3], &tilt_weight_[k],
                         joint_blocks_, &blocks),
        blocks);
  }
  iterations_ = iterations;
}

void PoseOptimizer::Add(ceres::CostFunction* term, const std::vector<double*>& blocks) {
  // Every term's blocks are active joints' (BindChain's), so this holds.
  if (!solver_->AddResidualBlock(term, blocks)) {
    std::fprintf(stderr, "PoseOptimizer: an energy term outside the optimised joints\n");
    std::abort();
  }
}

void PoseOptimizer::Optimize(std::span<const int> frames, std::span<const double> weights,
                             const SensorFrame& sensors, std::span<glm::dquat> pose) {
  // Below these a term counts as met (radians, metres, metres per frame^2).
  constexpr double kAngleFloor = 0.02, kPositionFloor = 0.01, kAccelFloor = 0.002;
  const size_t A = active_.size(), E = db_.joints.evaluation_joints.size();
  const std::vector<SensorSite>& sites = db_.layout.sensors.sites;
  const size_t S = sites.size();
  const size_t I = static_cast<size_t>(candidates_);
  const size_t n = std::min<size_t>(frames.size(), I);
  const double dt = 1.0 / db_.params.rate;
  const glm::dvec3 gravity = -wiimote::kStandardGravity * db_.mapping.up;
  std::copy(pose.begin(), pose.end(), rest_.begin());
  Kinematics(rest_, &x0_, &site_rot0_);

  for (size_t e = 0; e < E; ++e) {
    const glm::dvec3 o = -2.0 * x1_[e] + x2_[e];
    for (int k = 0; k < 3; ++k) smooth_offset_[e * 3 + k] = o[k];
  }
  pose_.Clear();
  motion_.Clear();
  smooth_.Clear();
  control_.Clear();
  for (size_t i = 0; i < n; ++i) {
    const double w = weights[i];
    const int f = frames[i];
    for (size_t a = 0; a < A; ++a) {
      const int j = active_[a];
      glm::dquat q = db_.LocalRotation(f, j);
      if (j == 0) q = glm::inverse(db_.Quat(db_.root_heading, f)) * q;
      const glm::dvec3 d = LogMap(glm::inverse(rest_[j]) * q);
      pose_.Add(a, KernelWeight(w_.prior * w_.pose * w, glm::length(d), kAngleFloor), &d[0]);
    }
    for (size_t e = 0; e < E; ++e) {
      const glm::dvec3 v = db_.Vec(db_.joint_velocities, f * E + e);
      const glm::dvec3 acc = db_.Vec(db_.joint_accelerations, f * E + e);
      const glm::dvec3 x = x1_[e] + v * dt + 0.5 * acc * dt * dt;  // eq. (6)
      const glm::dvec3 a2 = acc * dt * dt;
      const double wm = history_ >= 1 ? w_.prior * w_.motion * w : 0.0;
      const double ws = history_ >= 2 ? w_.prior * w_.smooth * w : 0.0;
      const glm::dvec3 o(smooth_offset_[e * 3], smooth_offset_[e * 3 + 1],
                         smooth_offset_[e * 3 + 2]);
      motion_.Add(e, KernelWeight(wm, glm::length(x0_[e] - x), kPositionFloor), &x[0]);
      smooth_.Add(e, KernelWeight(ws, glm::length(x0_[e] + o - a2), kAccelFloor), &a2[0]);
    }
    for (size_t s = 0; s < S; ++s) {
      const int t = site_target_[s];
      // Eq. (9): the measured acceleration in the root frame through the
      // previous pose's sensor frame, gravity removed.
      const glm::dvec3 a_hat = site_rot_[s] * sensors[static_cast<int>(sites[s])].accel + gravity;
      const glm::dvec3 v = db_.SiteVelocity(f, sites[s]);
      const glm::dvec3 x = x1_[t] + v * dt + 0.5 * a_hat * dt * dt;
      const double wc = history_ >= 1 ? w_.control * w : 0.0;
      control_.Add(s, KernelWeight(wc, glm::length(x0_[t] - x), kPositionFloor), &x[0]);
    }
  }
  pose_.Finish();
  motion_.Finish();
  smooth_.Finish();
  control_.Finish();
  if (orientation_) {
    const glm::dquat inv_ref =
        glm::inverse(sensors[static_cast<int>(sites[reference_site_])].orientation);
    const glm::dquat inv_ref0 = glm::inverse(site_rot0_[reference_site_]);
    for (size_t s = 0; s < S; ++s) {
      const glm::dquat m = inv_ref * sensors[static_cast<int>(sites[s])].orientation;
      orient_measured_[s * 4 + 0] = m.w;
      orient_measured_[s * 4 + 1] = m.x;
      orient_measured_[s * 4 + 2] = m.y;
      orient_measured_[s * 4 + 3] = m.z;
      const double angle = AngleBetween(m, inv_ref0 * site_rot0_[s]);
      orient_weight_[s] = KernelWeight(w_.orientation, angle, kAngleFloor);
    }
  }
  for (int s : tilt_sites_) {
    const glm::dvec3& up = db_.mapping.up;
    const glm::dvec3 m = glm::inverse(sensors[static_cast<int>(sites[s])].orientation) * up;
    for (int k = 0; k < 3; ++k) tilt_measured_[s * 3 + k] = m[k];
    const double chord = glm::length(glm::inverse(site_rot0_[s]) * up - m);
    tilt_weight_[s] = KernelWeight(w_.tilt, chord, kAngleFloor);
  }
  std::fill(delta_.begin(), delta_.end(), 0.0);
  solver_->Solve(iterations_, 1e-5);
  for (size_t a = 0; a < A; ++a) {
    const int j = active_[a];
    pose[j] = glm::normalize(
        rest_[j] * ExpMap(glm::dvec3(delta_[3 * a], delta_[3 * a + 1], delta_[3 * a + 2])));
  }
  x2_ = x1_;
  Kinematics(pose, &x1_, &site_rot_);
  ++history_;
}

void PoseOptimizer::Kinematics(std::span<const glm::dquat> pose, std::vector<glm::dvec3>* x,
                               std::vector<glm::dquat>* site_rot) {
  ForwardKinematicsJob job{&db_.skeleton, pose, fk_trans_, fk_pos_, fk_rot_};
  job.Run();
  const double unit = db_.mapping.metres_per_unit;
  for (size_t t = 0; t < targets_.size(); ++t) {
    const Target& target = targets_[t];
    (*x)[t] = (fk_pos_[target.joint] + fk_rot_[target.joint] * target.offset) * unit;
  }
  const std::vector<SensorSite>& sites = db_.layout.sensors.sites;
  for (size_t s = 0; s < sites.size(); ++s) {
    (*site_rot)[s] = fk_rot_[db_.joints.sites[static_cast<int>(sites[s])]];
  }
}
}  // namespace posewatch
