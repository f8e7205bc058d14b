#pragma once
// Energy minimisation of thesis 4.3 (eqs. 2-10), Ceres cost functions, over
// the root's tilt and the local rotations of every joint between the root
// and the evaluation joints and remotes. The problem is built once per
// person; a frame sets the starting pose, the candidates' targets and the
// weights, then takes a few Levenberg-Marquardt steps (DenseLeastSquares:
// no allocation per frame).

#include <memory>
#include <span>
#include <vector>

#include "server/database/motion_database.h"
#include "server/reconstruction/energy/dense_least_squares.h"
#include "server/reconstruction/energy/energy_terms.h"

namespace posewatch {

struct EnergyWeights {  // thesis values; orientation and tilt are this project's terms
  double control = 1.0;
  double prior = 5.0;
  double pose = 0.6;
  double motion = 0.2;
  double smooth = 0.2;
  double orientation = 30.0;  // measured on cmu-cc leave-one-out: see docs/results.md
  double tilt = 300.0;        // the remotes' tilts: measured the same way
};

class PoseOptimizer {
 public:
  // CANDIDATES: how many candidates each frame brings. ORIENTATION: add the
  // control terms on the remotes' relative orientations and tilts (without
  // it only the chest's tilt counts, when the chest gives the root).
  PoseOptimizer(const MotionDatabase& db, int candidates, bool orientation,
                const EnergyWeights& weights, int iterations);

  // POSE: local rotations, the root's relative to the heading; refined in
  // place. FRAMES and WEIGHTS: the candidates (database frames). SENSORS:
  // this frame's readings (accelerations for the control term, orientations
  // for the orientation term).
  void Optimize(std::span<const int> frames, std::span<const double> weights,
                const SensorFrame& sensors, std::span<glm::dquat> pose);

 private:
  // Root-frame positions of the targets and rotations of the remotes' joints.
  void Kinematics(std::span<const glm::dquat> pose, std::vector<glm::dvec3>* x,
                  std::vector<glm::dquat>* site_rot);

  const MotionDatabase& db_;
  EnergyWeights w_;
  bool orientation_;
  int candidates_;
  std::vector<int> active_;    // optimised joints, root first
  std::vector<double> delta_;  // 3 per active joint
  std::vector<double*> joint_blocks_;
  std::vector<glm::dquat> rest_;  // per joint
  struct Target {
    int joint = -1;
    glm::dvec3 offset{0.0};  // in the joint's frame, the skeleton's unit
  };
  std::vector<Target> targets_;   // evaluation joints, then remotes elsewhere
  std::vector<Chain> chains_;     // per target: root .. the last joint it turns with, ending at it
  std::vector<int> site_target_;  // per worn site: index into targets_
  std::vector<int> target_eval_;  // per target: evaluation joint index, or -1
  std::vector<Chain> site_chains_;  // per worn site: root .. site (for orientations)
  int reference_site_ = -1;         // index into the worn sites

  // Per-frame data the terms read.
  PooledTargets pose_, motion_, smooth_, control_;  // per active joint, target, target, site
  std::vector<double> smooth_offset_;
  std::vector<double> orient_measured_, orient_weight_;
  std::vector<int> tilt_sites_;  // worn sites whose tilt counts
  std::vector<double> up_, tilt_measured_, tilt_weight_;
  std::vector<double> zero_;

  // The last two refined poses: target positions and remotes' rotations.
  std::vector<glm::dvec3> x1_, x2_, x0_;  // x0: the starting pose's
  std::vector<glm::dquat> site_rot_, site_rot0_;
  int history_ = 0;
  std::vector<glm::dvec3> fk_pos_, fk_trans_;
  std::vector<glm::dquat> fk_rot_;

  void Add(ceres::CostFunction* term, const std::vector<double*>& blocks);

  std::unique_ptr<DenseLeastSquares> solver_;
  int iterations_ = 1;
};

}  // namespace posewatch
