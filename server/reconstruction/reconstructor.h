#pragma once
// One person's streaming reconstruction: database-rate sensor frames in,
// poses out. Deterministic; after construction it allocates nothing per
// frame outside Ceres' solver (the energy problem itself is built once).
// The server runs it live; posewatch-eval drives it offline.
//
// Methods (thesis chapters 4-5):
//   mean-pose  the database's mean pose (a reference)
//   knn        the nearest database frame of the current feature window (a reference)
//   olng       Online Lazy Neighborhood Graph over frames, candidates blended
//              with the path weights of eq. (1), then the energy of eqs. (2)-(10)
//              minimised with Ceres
//   ciolng     the thesis' method: clips found by their first frames (a kd-tree
//              n times smaller), each searched through for its best frame,
//              OLNG over those, candidates blended with the similarity weights
//              of eqs. (12)-(14), refined by the same energy, the lower foot
//              kept on the ground and the 7-tap filter of eq. (15)
// Both OLNG methods move the last pose on by the candidates' own motion
// before blending towards them (a motion-field step, see follow_gain): the
// candidate set changes from frame to frame, the motion should not.

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "server/database/motion_database.h"
#include "server/reconstruction/action_labeler.h"
#include "server/reconstruction/energy/pose_optimizer.h"
#include "server/reconstruction/lazy_neighborhood_graph.h"
#include "server/reconstruction/sensor_aligner.h"
#include "server/reconstruction/temporal_filter.h"

namespace posewatch {

enum class Method { kMeanPose, kKnn, kOlng, kCiolng };
Result<Method> ParseMethod(std::string_view name);
std::string_view MethodName(Method m);

struct ReconstructorOptions {
  Method method = Method::kCiolng;
  int k = 16;                       // nearest neighbours per frame
  int window = 4;                   // M: OLNG columns
  int candidates = 8;               // I: candidates blended (thesis K = 8 states)
  double best_weight = 0.75;        // eq. (13)
  double beta_root = 1000;          // eq. (12)
  int max_step = 3;                 // frames between joined frame nodes
  bool foot_contact = true;         // thesis 5.3 (ciolng)
  bool temporal_filter = true;      // eq. (15) (ciolng)
  double contact_height = 0.05;     // m: a lower foot below this is standing
  double label_time_constant = 10;  // frames
  // Motion-field step (olng, ciolng): the last pose moves on as the
  // candidates moved since their previous frames, then closes this fraction
  // of the gap to their blend. Lower is smoother and strays further from the
  // candidates; 1 with follow_full_gap_deg 0 is the plain blend. Measured:
  // docs/results.md.
  double follow_gain = 0.5;
  // A joint's gap to the blend under this is closed more slowly, in
  // proportion (CarryOn): 0 for the same gain at any gap.
  double follow_full_gap_deg = 10;
  double follow_height_gain = 0.2;  // the same for the root's height
  // The fraction of the way the root's horizontal velocity (every method)
  // and the heading (where the chest remote gives it) move each frame to
  // what the remote and the candidates give; 1: at once. Lower keeps the
  // remote's noise and the candidates' jumps out of the body's path, and
  // lags a turn.
  double follow_root_gain = 0.5;
  // Energy minimisation (eqs. 2-10) of the blended candidates: olng always,
  // ciolng when set; with acc+ori features it adds the orientation term and
  // holds every remote's tilt (else the chest's).
  bool ciolng_energy = true;
  EnergyWeights energy;
  int energy_iterations = 1;  // one reweighted Gauss-Newton step: more change nothing measurable
  // Leave-one-out evaluation: never return frames of this database take.
  int exclude_take = -1;
};

class Reconstructor {
 public:
  // DB must outlive the reconstructor.
  static Result<std::unique_ptr<Reconstructor>> Create(const MotionDatabase& db,
                                                       const ReconstructorOptions& options);

  // One sensor sample in, at any rate: it is aligned to the database rate
  // and SINK(const PoseFrame&) gets every pose that becomes ready.
  template <class Sink>
  void PushSample(const SensorInput& sample, Sink&& sink) {
    aligner_.Push(sample, [&](const AlignedFrame& frame) {
      if (Push(frame, &ready_)) sink(static_cast<const PoseFrame&>(ready_));
    });
  }

  // One database-rate frame in, any values (see SanitizeReading). Returns
  // true and fills OUT (sized by MakePose) when a pose is ready; poses come
  // LatencyFrames() behind.
  bool Push(const AlignedFrame& frame, PoseFrame* out);
  // After the last frame: the delayed poses, one per call, until false.
  bool Flush(PoseFrame* out);

  PoseFrame MakePose() const;
  int LatencyFrames() const { return filter_.latency(); }
  const std::vector<std::string>& labels() const { return labels_; }

 private:
  Reconstructor(const MotionDatabase& db, const ReconstructorOptions& options);

  void Search(const AlignedFrame& frame);
  void RefineInClip(int* frame, float* squared_distance) const;
  void Choose();
  void Compose(const AlignedFrame& frame);
  // The database frame a candidate moved on from: the one before, in its take.
  int StepFrom(int frame) const;
  void KeepFeetOnGround();

  const MotionDatabase& db_;
  ReconstructorOptions options_;
  std::vector<std::string> labels_;
  std::vector<int> take_label_;
  bool chest_root_;

  // Feature window: the last layout.window frames, oldest first.
  std::vector<SensorFrame> history_;
  std::vector<const SensorFrame*> window_;
  int frames_seen_ = 0;
  std::vector<float> raw_feature_, feature_;
  std::vector<int> hits_, hit_takes_;
  std::vector<float> hit_dist_;
  std::vector<int> search_rows_;  // what the index returns, before exclusion
  std::vector<float> search_dist_;
  LazyNeighborhoodGraph graph_;

  // Candidates of the current frame, best first.
  std::vector<int> cand_frame_;
  std::vector<float> cand_cost_, path_weight_;
  int candidate_count_ = 0;
  std::vector<double> cand_dist_, cand_weight_;
  std::vector<int> cand_label_;
  std::vector<std::span<const glm::dquat>> cand_pose_;
  std::vector<glm::dquat> cand_rot_;      // candidates x joints
  std::vector<glm::dquat> cand_heading_;  // each one's root heading from its chest remote's
  std::vector<std::pair<float, int>> order_;

  AlignedFrame input_;  // the frame being reconstructed, sanitised

  // Output state.
  int best_frame_ = -1;
  glm::dvec3 root_{0.0};
  glm::dquat heading_{1, 0, 0, 0};
  glm::dvec3 velocity_{0.0};  // the root's, in the body's heading frame
  bool placed_ = false;
  PoseFrame pose_, ready_;
  SensorAligner aligner_;
  ActionLabeler labeler_;
  TemporalFilter filter_;
  std::vector<glm::dvec3> fk_pos_;
  std::vector<glm::dquat> fk_rot_;
  std::vector<glm::dvec3> translations_;
  std::vector<glm::dquat> previous_;  // the last pose, root relative to the heading
  int frames_composed_ = 0;
  std::unique_ptr<PoseOptimizer> optimizer_;
};

}  // namespace posewatch
