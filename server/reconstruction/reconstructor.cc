#include "server/reconstruction/reconstructor.h"

#include <algorithm>
#include <cmath>

#include "common/math/rotation.h"
#include "common/skeleton/forward_kinematics.h"
#include "server/database/action_labels.h"
#include "server/reconstruction/pose_blend.h"

namespace posewatch {
namespace {

glm::dquat Orientation(const float* sensor) {
  return glm::dquat(sensor[6], sensor[7], sensor[8], sensor[9]);
}

}  // namespace

Result<Method> ParseMethod(std::string_view name) {
  if (name == "mean-pose") return Method::kMeanPose;
  if (name == "knn") return Method::kKnn;
  if (name == "olng") return Method::kOlng;
  if (name == "ciolng") return Method::kCiolng;
  return Error{"unknown method '" + std::string(name) + "' (known: mean-pose, knn, olng, ciolng)"};
}

std::string_view MethodName(Method m) {
  switch (m) {
    case Method::kMeanPose:
      return "mean-pose";
    case Method::kKnn:
      return "knn";
    case Method::kOlng:
      return "olng";
    case Method::kCiolng:
      return "ciolng";
  }
  return "?";
}

Result<std::unique_ptr<Reconstructor>> Reconstructor::Create(const MotionDatabase& db,
                                                             const ReconstructorOptions& o) {
  if (o.k < 1 || o.window < 1 || o.candidates < 1 || o.candidates > o.k) {
    return Error{"need k >= 1, window >= 1 and 1 <= candidates <= k"};
  }
  if (!(o.best_weight > 0 && o.best_weight <= 1)) return Error{"best weight must be in (0, 1]"};
  if (!(o.follow_gain > 0 && o.follow_gain <= 1 && o.follow_height_gain > 0 &&
        o.follow_height_gain <= 1 && o.follow_root_gain > 0 && o.follow_root_gain <= 1)) {
    return Error{"follow gains must be in (0, 1]"};
  }
  if (!(o.follow_full_gap_deg >= 0 && o.follow_full_gap_deg <= 180)) {
    return Error{"the follow gap must be in [0, 180] degrees"};
  }
  if (db.frame_count == 0 || !db.index.built() || !db.clip_index.built()) {
    return Error{"the database has no search index"};
  }
  if (db.mean_pose.size() != static_cast<size_t>(db.joint_count())) {
    return Error{"the database has no mean pose (ComputeMeanPoseAndTPose)"};
  }
  return std::unique_ptr<Reconstructor>(new Reconstructor(db, o));
}

Reconstructor::Reconstructor(const MotionDatabase& db, const ReconstructorOptions& o)
    : db_(db),
      options_(o),
      labels_(ActionLabels()),
      chest_root_(db.layout.sensors.chest_orientation),
      history_(db.layout.window),
      window_(db.layout.window),
      raw_feature_(db.layout.Dimension()),
      feature_(db.search_dim()),
      hits_(o.k),
      hit_takes_(o.k),
      hit_dist_(o.k),
      // Excluding a take costs more neighbours: its own frames come first.
      search_rows_(o.exclude_take >= 0 ? 8 * o.k : o.k),
      search_dist_(search_rows_.size()),
      graph_(o.window, o.k, o.max_step),
      cand_frame_(o.k),
      cand_cost_(o.k),
      path_weight_(o.k),
      cand_dist_(o.k),
      cand_weight_(o.k),
      cand_label_(o.k),
      cand_pose_(o.k),
      cand_rot_(static_cast<size_t>(o.k) * db.joint_count()),
      cand_heading_(o.k),
      order_(o.k),
      aligner_(db.params.rate),
      labeler_(static_cast<int>(labels_.size()), o.label_time_constant),
      filter_(db.joint_count(), o.temporal_filter && o.method == Method::kCiolng),
      fk_pos_(db.joint_count()),
      fk_rot_(db.joint_count()),
      translations_(db.joint_count()),
      previous_(db.joint_count()) {
  for (const DatabaseTake& t : db.takes) {
    const auto it = std::find(labels_.begin(), labels_.end(), t.label);
    take_label_.push_back(static_cast<int>(it - labels_.begin()));
  }
  pose_ = ready_ = MakePose();
  if (o.method == Method::kOlng || (o.method == Method::kCiolng && o.ciolng_energy)) {
    optimizer_ = std::make_unique<PoseOptimizer>(
        db, o.candidates, db.params.features == FeatureSet::kAccOri, o.energy, o.energy_iterations);
  }
  for (int j = 0; j < db.joint_count(); ++j) translations_[j] = db.skeleton.joints[j].offset;
}

PoseFrame Reconstructor::MakePose() const {
  PoseFrame p;
  p.rotations.assign(db_.joint_count(), glm::dquat(1, 0, 0, 0));
  return p;
}

void Reconstructor::Search(const AlignedFrame& frame) {
  // Shift the feature window; before it is full the first frame stands in.
  std::rotate(history_.begin(), history_.begin() + 1, history_.end());
  history_.back() = frame.readings;
  // Sites that went quiet take the readings the current reconstruction implies.
  pose_.missing_sites = 0;
  for (SensorSite s : db_.layout.sensors.sites) {
    const int i = static_cast<int>(s);
    if (frame.present[i]) continue;
    pose_.missing_sites |= 1u << i;
    if (best_frame_ < 0) continue;
    const float* db_site = db_.Sensor(best_frame_, s);
    SensorReading& r = history_.back()[i];
    r.accel = glm::dvec3(db_site[0], db_site[1], db_site[2]);
    r.gyro = glm::dvec3(db_site[3], db_site[4], db_site[5]);
    const glm::dquat db_chest = Orientation(db_.Sensor(best_frame_, SensorSite::kChest));
    r.orientation = frame.readings[static_cast<int>(SensorSite::kChest)].orientation *
                    glm::inverse(db_chest) * Orientation(db_site);
  }
  ++frames_seen_;
  const int n = static_cast<int>(history_.size());
  for (int w = 0; w < n; ++w) window_[w] = &history_[std::max(w, n - frames_seen_)];
  ComputeFeature(db_.layout, window_, raw_feature_);
  db_.projection.Apply(raw_feature_, feature_);

  const bool clips = options_.method == Method::kCiolng;
  const FeatureIndex& index = clips ? db_.clip_index : db_.index;
  const int returned = index.Search(feature_, search_rows_, search_dist_);
  int found = 0;
  for (int i = 0; i < returned && found < options_.k; ++i) {
    int f = clips ? db_.clip_start[search_rows_[i]] : db_.indexed_frames[search_rows_[i]];
    if (db_.frame_take[f] == options_.exclude_take) continue;
    float d2 = search_dist_[i];
    if (clips) RefineInClip(&f, &d2);
    hits_[found] = f;
    hit_takes_[found] = db_.frame_take[f];
    hit_dist_[found] = std::sqrt(d2);
    ++found;
  }
  if (found == 0) {  // nothing, or only the excluded take, was near: keep the last choice
    hits_[0] = best_frame_ >= 0                                     ? best_frame_
               : options_.exclude_take == 0 && db_.takes.size() > 1 ? db_.takes[1].first_frame
                                                                    : 0;
    hit_takes_[0] = db_.frame_take[hits_[0]];
    hit_dist_[0] = returned > 0 ? std::sqrt(search_dist_[0]) : 1e6f;
    found = 1;
  }
  if (options_.method == Method::kOlng || clips) {
    graph_.Update(std::span<const int>(hits_.data(), found),
                  std::span<const int>(hit_takes_.data(), found),
                  std::span<const float>(hit_dist_.data(), found));
  }
}

// The clip found by its first frame is searched through for the frame that
// matches best: the clip tree is n times smaller, the state still frame-exact.
void Reconstructor::RefineInClip(int* frame, float* squared_distance) const {
  const int start = *frame;
  const int end = std::min(start + db_.params.clip_length, static_cast<int>(db_.frame_count));
  const int dim = db_.search_dim();
  for (int f = start + 1; f < end && db_.frame_take[f] == db_.frame_take[start]; ++f) {
    const float* row = db_.FeatureRow(f);
    if (row == nullptr) continue;
    float d2 = 0;
    for (int c = 0; c < dim; ++c) d2 += (row[c] - feature_[c]) * (row[c] - feature_[c]);
    if (d2 < *squared_distance) {
      *squared_distance = d2;
      *frame = f;
    }
  }
}

void Reconstructor::Choose() {
  int n = 0;
  if (options_.method == Method::kKnn) {
    cand_frame_[0] = hits_[0];
    cand_weight_[0] = 1.0;
    n = 1;
  } else {
    const std::span<const GraphNode> nodes = graph_.Newest();
    for (size_t i = 0; i < nodes.size(); ++i) order_[i] = {nodes[i].path_cost, static_cast<int>(i)};
    std::sort(order_.begin(), order_.begin() + nodes.size());
    n = std::min<int>(options_.candidates, static_cast<int>(nodes.size()));
    for (int c = 0; c < n; ++c) {
      const GraphNode& node = nodes[order_[c].second];
      const DatabaseTake& t = db_.takes[node.take];
      cand_frame_[c] = std::min(node.frame, t.first_frame + t.frame_count - 1);
      cand_cost_[c] = node.path_cost;
    }
    if (options_.method == Method::kOlng) {
      PathWeights(std::span<const float>(cand_cost_.data(), n),
                  std::span<float>(path_weight_.data(), n));
      for (int c = 0; c < n; ++c) cand_weight_[c] = path_weight_[c];
    } else {
      // Eq. (12): distance of each candidate's state to the best one's. The
      // bone-length-weighted rotated bone vectors are summed here as what
      // they add up to, the joints' root-frame positions.
      const int E = db_.evaluation_joint_count();
      const int b = cand_frame_[0];
      for (int c = 0; c < n; ++c) {
        const int f = cand_frame_[c];
        const glm::dvec3 dv = db_.Vec(db_.root_velocity, f) - db_.Vec(db_.root_velocity, b);
        double d2 = options_.beta_root * glm::dot(dv, dv);
        for (int e = 0; e < E; ++e) {
          const glm::dvec3 dx = db_.JointPosition(f, e) - db_.JointPosition(b, e);
          d2 += glm::dot(dx, dx);
        }
        cand_dist_[c] = std::sqrt(d2);
      }
      SimilarityWeights(std::span<const double>(cand_dist_.data(), n), 0, options_.best_weight,
                        std::span<double>(cand_weight_.data(), n));
    }
  }
  candidate_count_ = n;
  best_frame_ = cand_frame_[0];
}

int Reconstructor::StepFrom(int frame) const {
  return frame > db_.takes[db_.frame_take[frame]].first_frame ? frame - 1 : frame;
}

void Reconstructor::Compose(const AlignedFrame& frame) {
  const int J = db_.joint_count();
  const int n = candidate_count_;
  const glm::dvec3& up = db_.mapping.up;
  const double dt = 1.0 / db_.params.rate;
  const std::span<const double> weights(cand_weight_.data(), n);
  const bool follow = options_.method == Method::kOlng || options_.method == Method::kCiolng;

  if (options_.method == Method::kMeanPose) {
    std::copy(db_.mean_pose.begin(), db_.mean_pose.end(), pose_.rotations.begin());
  } else {
    for (int c = 0; c < n; ++c) {
      glm::dquat* rot = &cand_rot_[static_cast<size_t>(c) * J];
      const int f = cand_frame_[c];
      for (int j = 0; j < J; ++j) rot[j] = db_.LocalRotation(f, j);
      // The root as seen from the body's own heading, so candidates facing
      // other ways blend.
      rot[0] = glm::inverse(db_.Quat(db_.root_heading, f)) * rot[0];
      cand_pose_[c] = std::span<const glm::dquat>(rot, J);
      cand_label_[c] = take_label_[db_.frame_take[f]];
    }
    BlendRotations(std::span(cand_pose_.data(), n), weights, pose_.rotations);
    if (follow && frames_composed_ > 0) {
      for (int j = 0; j < J; ++j) {
        glm::dvec3 step(0.0);
        for (int c = 0; c < n; ++c) {
          const int from = StepFrom(cand_frame_[c]);
          glm::dquat q = db_.LocalRotation(from, j);
          if (j == 0) q = glm::inverse(db_.Quat(db_.root_heading, from)) * q;
          step += weights[c] * LogMap(glm::inverse(q) * cand_pose_[c][j]);
        }
        pose_.rotations[j] = CarryOn(previous_[j], step, pose_.rotations[j], options_.follow_gain,
                                     glm::radians(options_.follow_full_gap_deg));
      }
    }
    if (optimizer_) {
      optimizer_->Optimize(std::span<const int>(cand_frame_.data(), n), weights, history_.back(),
                           pose_.rotations);
    }
    std::copy(pose_.rotations.begin(), pose_.rotations.end(), previous_.begin());
    labeler_.Vote(std::span<const int>(cand_label_.data(), n), weights);
  }

  // Heading: from the chest remote when it gives the root (set 5), turned
  // by the candidates' own heading of the root from the chest, blended (the
  // best one's alone jumps when another becomes best). Else carried on by
  // the best candidate's own turning.
  const int best = best_frame_;
  const double root_gain = frames_composed_ > 0 ? options_.follow_root_gain : 1.0;
  if (chest_root_ && best >= 0 && n > 0) {
    for (int c = 0; c < n; ++c) {
      const int f = cand_frame_[c];
      cand_heading_[c] = glm::inverse(Twist(Orientation(db_.Sensor(f, SensorSite::kChest)), up)) *
                         db_.Quat(db_.root_heading, f);
    }
    const glm::dquat live = frame.readings[static_cast<int>(SensorSite::kChest)].orientation;
    const glm::dquat measured = glm::normalize(
        Twist(live, up) * BlendRotation(std::span(cand_heading_.data(), n), weights));
    heading_ = glm::normalize(glm::slerp(heading_, measured, root_gain));
  } else if (best >= 0 && StepFrom(best) != best) {
    const glm::dquat turn =
        db_.Quat(db_.root_heading, best) * glm::inverse(db_.Quat(db_.root_heading, StepFrom(best)));
    heading_ = glm::normalize(Twist(turn, up) * heading_);
  }
  pose_.rotations[0] = glm::normalize(heading_ * pose_.rotations[0]);

  // Root: horizontal motion integrated from the candidates' velocities,
  // height above the ground blended.
  double height = db_.mean_height;
  glm::dvec3 velocity(0.0);
  if (options_.method != Method::kMeanPose) {
    height = 0;
    for (int c = 0; c < n; ++c) {
      height += weights[c] * db_.root_height[cand_frame_[c]];
      velocity += weights[c] * db_.Vec(db_.root_velocity, cand_frame_[c]);
    }
    if (follow && frames_composed_ > 0) {
      double step = 0;
      for (int c = 0; c < n; ++c) {
        const int f = cand_frame_[c];
        step += weights[c] * (db_.root_height[f] - db_.root_height[StepFrom(f)]);
      }
      const double carried = glm::dot(root_, up) + step;
      height = carried + options_.follow_height_gain * (height - carried);
    }
  }
  ++frames_composed_;
  velocity_ += root_gain * (velocity - velocity_);
  glm::dvec3 horizontal = heading_ * velocity_ * dt;
  horizontal -= glm::dot(horizontal, up) * up;
  root_ += horizontal;
  root_ = root_ - glm::dot(root_, up) * up + height * up;
  pose_.root_position = root_;
  pose_.label = labeler_.label();
  pose_.confidence = labeler_.confidence();
  pose_.time = frame.time;
}

void Reconstructor::KeepFeetOnGround() {
  const glm::dvec3& up = db_.mapping.up;
  const double unit = db_.mapping.metres_per_unit;
  translations_[0] = pose_.root_position / unit;
  ForwardKinematicsJob job{&db_.skeleton, pose_.rotations, translations_, fk_pos_, fk_rot_};
  job.Run();
  double lowest = INFINITY;
  for (int j :
       {db_.joints.left_foot, db_.joints.left_toe, db_.joints.right_foot, db_.joints.right_toe}) {
    lowest = std::min(lowest, glm::dot(fk_pos_[j], up) * unit);
  }
  // Below the ground, or just above it while standing: the lower foot goes
  // onto the ground. Clearly above it (a jump) stays in the air.
  if (lowest < options_.contact_height) {
    pose_.root_position -= lowest * up;
    root_ = pose_.root_position;
  }
}

bool Reconstructor::Push(const AlignedFrame& in, PoseFrame* out) {
  // Whatever a caller hands in, the search and the solver see finite,
  // bounded readings: one that cannot be made so counts as not sent.
  AlignedFrame& frame = input_;
  frame.time = std::isfinite(in.time) ? in.time : frame.time;
  frame.present = in.present;
  for (int s = 0; s < kSensorSiteCount; ++s) {
    if (!SanitizeReading(in.readings[s], &frame.readings[s])) {
      frame.readings[s] = SensorReading{};
      frame.present.reset(s);
    }
  }
  if (options_.method != Method::kMeanPose) {
    Search(frame);
    Choose();
  } else {
    candidate_count_ = 0;
    pose_.missing_sites = 0;
  }
  Compose(frame);
  if (options_.method == Method::kCiolng && options_.foot_contact) KeepFeetOnGround();
  return filter_.Push(pose_, out);
}

bool Reconstructor::Flush(PoseFrame* out) {
  return filter_.Flush(out);
}

}  // namespace posewatch
