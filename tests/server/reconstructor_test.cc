#include "server/reconstruction/reconstructor.h"

#include <gtest/gtest.h>

#include "server/database/database_cache.h"
#include "server/eval/evaluation.h"
#include "tests/support/cmu_database.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

EvalResult Reconstruct(Method method, NoiseModel noise, double rate,
                       const char* take = "cmu-cc/007_02.bvh", bool leave_one_out = true) {
  EvalOptions o;
  o.leave_one_out = leave_one_out;
  o.tests = {testing::MocapDir() / take};
  o.reconstructor.method = method;
  o.noise = noise;
  o.rate = rate;
  Result<EvalResult> r = Evaluate(testing::CmuDatabase(), o);
  EXPECT_TRUE(r) << r.error().message;
  return r ? *r : EvalResult{};
}

// A database take reconstructed from its own exact sensors, at the database
// rate, finds itself: near-zero error.
TEST(Reconstructor, OwnNoiselessSensorsReconstructTheTake) {
  const double rate = testing::CmuDatabase().params.rate;
  const EvalResult knn =
      Reconstruct(Method::kKnn, NoiseModel::kNone, rate, "cmu-cc/007_02.bvh", false);
  ASSERT_EQ(knn.takes.size(), 1u);
  EXPECT_FALSE(knn.takes[0].left_out);
  EXPECT_LT(knn.total.mean_joint_error_cm, 0.5);
  const EvalResult ciolng =
      Reconstruct(Method::kCiolng, NoiseModel::kNone, rate, "cmu-cc/007_02.bvh", false);
  EXPECT_LT(ciolng.total.mean_joint_error_cm, 3.0);
  EXPECT_GT(ciolng.total.action_accuracy, 0.9);  // 007_02 is a walk
}

// Per-joint errors: one per evaluation joint, named, averaging to the mean
// error; the spine nearer than a foot (cmu-cc: 2.6 against 20 cm).
TEST(Reconstructor, PerJointErrorsAverageToTheMeanError) {
  const EvalResult r = Reconstruct(Method::kCiolng, NoiseModel::kWiimote, 100);
  ASSERT_EQ(r.total.per_joint_cm.size(), r.joint_names.size());
  ASSERT_EQ(r.joint_names.size(), testing::CmuDatabase().joints.evaluation_joints.size());
  double sum = 0;
  for (double e : r.total.per_joint_cm) sum += e;
  EXPECT_NEAR(sum / r.total.per_joint_cm.size(), r.total.mean_joint_error_cm, 1e-6);
  ASSERT_EQ(r.takes[0].metrics.per_joint_cm.size(), r.total.per_joint_cm.size());
  for (size_t e = 0; e < r.total.per_joint_cm.size(); ++e) {  // one take: the same
    EXPECT_NEAR(r.takes[0].metrics.per_joint_cm[e], r.total.per_joint_cm[e], 1e-9);
  }
  const auto at = [&](const std::string& name) {
    const auto it = std::find(r.joint_names.begin(), r.joint_names.end(), name);
    EXPECT_NE(it, r.joint_names.end()) << name;
    return it == r.joint_names.end() ? 0.0 : r.total.per_joint_cm[it - r.joint_names.begin()];
  };
  EXPECT_NEAR(at("CC_Base_Hip"), 0, 1e-9);  // the root: joints are scored relative to it
  EXPECT_LT(at("CC_Base_Spine02"), at("CC_Base_R_Foot"));
}

TEST(Reconstructor, IsDeterministic) {
  const EvalResult a = Reconstruct(Method::kCiolng, NoiseModel::kWiimote, 100);
  const EvalResult b = Reconstruct(Method::kCiolng, NoiseModel::kWiimote, 100);
  EXPECT_EQ(a.total.mean_joint_error_cm, b.total.mean_joint_error_cm);
  EXPECT_EQ(a.total.jitter, b.total.jitter);
}

// The heading and the root's velocity close half the gap each frame: the
// chest remote's noise and the candidates' jumps stay out of the body's
// path (jitter is measured on world positions), and the pose is the same.
TEST(Reconstructor, TheBodysPathIsSmoothedAndThePoseUnchanged) {
  EvalOptions o;
  o.leave_one_out = true;
  o.tests = {testing::MocapDir() / "cmu-cc/007_02.bvh"};
  o.noise = NoiseModel::kWiimote;
  Result<EvalResult> smoothed = Evaluate(testing::CmuDatabase(), o);
  ASSERT_TRUE(smoothed) << smoothed.error().message;
  o.reconstructor.follow_root_gain = 1;
  Result<EvalResult> raw = Evaluate(testing::CmuDatabase(), o);
  ASSERT_TRUE(raw) << raw.error().message;
  EXPECT_LT(smoothed->total.jitter, 0.95 * raw->total.jitter);
  EXPECT_NEAR(smoothed->total.mean_joint_error_cm, raw->total.mean_joint_error_cm, 0.05);
}

TEST(Reconstructor, LeaveOneOutExcludesTheTakeItself) {
  EvalOptions o;
  o.tests = {testing::CmuDatabase().takes[10].file};
  o.noise = NoiseModel::kNone;
  o.rate = testing::CmuDatabase().params.rate;
  o.reconstructor.method = Method::kKnn;
  Result<EvalResult> r = Evaluate(testing::CmuDatabase(), o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->takes[0].left_out);
  // Without its own frames the take is no longer found exactly.
  EXPECT_GT(r->total.mean_joint_error_cm, 2.0);
}

// Methods compared in one run, same take, seed and noise: the references
// are beaten.
TEST(Reconstructor, MethodsBeatTheMeanPose) {
  const double mean = Reconstruct(Method::kMeanPose, NoiseModel::kWiimote, 100, "cmu-cc/006_01.bvh")
                          .total.mean_joint_error_cm;
  for (Method m : {Method::kKnn, Method::kOlng, Method::kCiolng}) {
    const EvalResult r = Reconstruct(m, NoiseModel::kWiimote, 100, "cmu-cc/006_01.bvh");
    EXPECT_LT(r.total.mean_joint_error_cm, mean) << MethodName(m);
  }
  // The temporal filter and blending make ciolng far smoother than per-frame kNN.
  EXPECT_LT(Reconstruct(Method::kCiolng, NoiseModel::kWiimote, 100).total.jitter,
            0.5 * Reconstruct(Method::kKnn, NoiseModel::kWiimote, 100).total.jitter);
}

TEST(Reconstructor, DroppedSensorMidStreamIsReportedAndSurvived) {
  Result<std::unique_ptr<Reconstructor>> rec = Reconstructor::Create(testing::CmuDatabase(), {});
  ASSERT_TRUE(rec) << rec.error().message;
  // Replay a database take's own sensors; the left wrist goes quiet halfway.
  const DatabaseTake& take = testing::CmuDatabase().takes[5];
  PoseFrame pose = (*rec)->MakePose();
  int poses = 0, flagged = 0;
  for (int i = 0; i < take.frame_count; ++i) {
    const int f = take.first_frame + i;
    AlignedFrame frame;
    frame.time = i / testing::CmuDatabase().params.rate;
    for (int s = 0; s < kSensorSiteCount; ++s) {
      const float* x = testing::CmuDatabase().Sensor(f, static_cast<SensorSite>(s));
      frame.readings[s].accel = glm::dvec3(x[0], x[1], x[2]);
      frame.readings[s].gyro = glm::dvec3(x[3], x[4], x[5]);
      frame.readings[s].orientation = glm::dquat(x[6], x[7], x[8], x[9]);
    }
    frame.present.set();
    if (i > take.frame_count / 2) frame.present.reset(static_cast<int>(SensorSite::kLeftWrist));
    if ((*rec)->Push(frame, &pose)) {
      ++poses;
      flagged += (pose.missing_sites >> static_cast<int>(SensorSite::kLeftWrist)) & 1;
      for (const glm::dquat& q : pose.rotations) ASSERT_TRUE(std::isfinite(q.w));
    }
  }
  while ((*rec)->Flush(&pose)) ++poses;
  EXPECT_EQ(poses, take.frame_count);
  EXPECT_GT(flagged, take.frame_count / 2 - 5);
}

TEST(Reconstructor, BadOptionsAndInputsAreErrors) {
  ReconstructorOptions o;
  o.candidates = 20;  // more than k
  EXPECT_FALSE(Reconstructor::Create(testing::CmuDatabase(), o));
  o = {};
  o.follow_gain = 0;  // would never come back to the candidates
  EXPECT_FALSE(Reconstructor::Create(testing::CmuDatabase(), o));
  o = {};
  o.follow_root_gain = 1.5;  // would overshoot every turn
  EXPECT_FALSE(Reconstructor::Create(testing::CmuDatabase(), o));
  o = {};
  o.follow_full_gap_deg = -1;
  EXPECT_FALSE(Reconstructor::Create(testing::CmuDatabase(), o));
  EXPECT_EQ(ParseMethod("magic").error().message,
            "unknown method 'magic' (known: mean-pose, knn, olng, ciolng)");
  EvalOptions e;
  e.tests = {testing::MocapDir() / "xia/old_13_000.bvh"};
  Result<EvalResult> r = Evaluate(testing::CmuDatabase(), e);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("differs from the database's (cc-base)"), std::string::npos)
      << r.error().message;
}

// The network checks physical limits; the reconstruction itself must still
// take anything finite (or not) without crashing or emitting a non-finite pose.
TEST(Reconstructor, SurvivesExtremeInputs) {
  const double extremes[] = {1e20,
                             -1e20,
                             1e308,
                             -1e308,
                             std::numeric_limits<double>::max(),
                             std::numeric_limits<double>::denorm_min(),
                             0.0,
                             std::numeric_limits<double>::infinity(),
                             std::numeric_limits<double>::quiet_NaN()};
  for (Method m : {Method::kKnn, Method::kOlng, Method::kCiolng}) {
    ReconstructorOptions o;
    o.method = m;
    Result<std::unique_ptr<Reconstructor>> rec = Reconstructor::Create(testing::CmuDatabase(), o);
    ASSERT_TRUE(rec) << rec.error().message;
    PoseFrame pose = (*rec)->MakePose();
    int poses = 0;
    for (int i = 0; i < 60; ++i) {
      const double x = extremes[i % std::size(extremes)];
      AlignedFrame frame;
      frame.time = i / testing::CmuDatabase().params.rate;
      for (int s = 0; s < kSensorSiteCount; ++s) {
        frame.readings[s].accel = glm::dvec3(x, -x, x * (s % 2));
        frame.readings[s].gyro = glm::dvec3(-x, x, 0);
        frame.readings[s].orientation =
            i % 3 == 0 ? glm::dquat(x, 0, 0, 0) : glm::dquat(1, 0, 0, 0);
      }
      frame.present.set();
      if ((*rec)->Push(frame, &pose)) {
        ++poses;
        ASSERT_TRUE(std::isfinite(pose.root_position.x) && std::isfinite(pose.root_position.y) &&
                    std::isfinite(pose.root_position.z))
            << MethodName(m) << " frame " << i;
        for (const glm::dquat& q : pose.rotations) {
          ASSERT_TRUE(std::isfinite(q.w) && std::isfinite(q.x)) << MethodName(m) << " frame " << i;
        }
      }
    }
    EXPECT_GT(poses, 50) << MethodName(m);
  }
}

// Sensor samples with gaps and jumps in time go through the aligner in
// steps: a day-long silence costs a frame, not a frame per tick.
TEST(Reconstructor, TimeJumpsCostOneStep) {
  Result<std::unique_ptr<Reconstructor>> rec = Reconstructor::Create(testing::CmuDatabase(), {});
  ASSERT_TRUE(rec) << rec.error().message;
  int poses = 0;
  SensorInput in;
  in.present.set();
  for (int s = 0; s < kSensorSiteCount; ++s) in.readings[s].accel = {0, 9.8, 0};
  for (double t : {0.0, 0.01, 0.02, 86'400.0, 86'400.01, 1e9, 1e9 + 0.5}) {
    in.time = t;
    (*rec)->PushSample(in, [&](const PoseFrame&) { ++poses; });
  }
  EXPECT_LT(poses, 20);
}

}  // namespace
}  // namespace posewatch
