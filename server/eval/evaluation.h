#pragma once
// Offline evaluation of the streaming reconstruction against ground-truth
// takes, exactly as shared/docs/evaluation-protocol.md defines it: virtual
// sensors of each test take at the sensor rate through a noise model, fed to
// the same Reconstructor the server runs, scored root- and heading-aligned.

#include <filesystem>
#include <string>
#include <vector>

#include "common/motion/prepared_take.h"
#include "common/sensors/virtual_sensors.h"
#include "server/database/motion_database.h"
#include "server/reconstruction/reconstructor.h"
#include "server/surveillance/surveillance_monitor.h"

namespace posewatch {

struct EvalOptions {
  std::vector<std::filesystem::path> db_folders;
  std::vector<std::filesystem::path> tests;  // files or folders
  ReconstructorOptions reconstructor;
  NoiseModel noise = NoiseModel::kWiimote;
  double rate = 100;  // sensor rate
  uint64_t seed = 1;
  std::filesystem::path out_dir;  // optional: reconstructed BVH per take
  // A test take that is also a database take is searched without its own
  // frames (the protocol's leave-one-out); off only to check that a take can
  // find itself.
  bool leave_one_out = true;
  AlertRuleOptions alert_rules;  // the live rules, run over every test take
};

struct Metrics {
  int frames = 0;  // scored frames (after the warm-up second)
  double mean_joint_error_cm = 0;
  double p90_joint_error_cm = 0;
  double mean_angle_error_deg = 0;
  double root_height_error_cm = 0;
  double jitter = 0;
  double jitter_gt = 0;
  double action_accuracy = 0;
  // Mean error of each evaluation joint (the database mapping's order), cm.
  std::vector<double> per_joint_cm;
};

struct TakeResult {
  std::string file;
  int frames = 0;  // reconstructed frames
  std::string label;
  bool left_out = false;  // its own take was excluded from the database
  Metrics metrics;
  double frames_per_second = 0;
  std::vector<double> frame_errors_cm;  // per scored frame, for totals
  std::vector<AlertEvent> alerts;       // what the live alert rules would have raised
};

struct EvalResult {
  std::vector<std::string> joint_names;  // the evaluation joints, as per_joint_cm orders them
  std::vector<TakeResult> takes;
  Metrics total;
  double frames_per_second = 0;
  double p50_frame_ms = 0, p99_frame_ms = 0;
  int latency_frames = 0;  // the temporal filter's delay
  int test_frames = 0;
};

// Scores one reconstructed take against its ground truth (both at the
// database rate), the warm-up second left out. TRUTH is the prepared test take.
Metrics ScoreTake(const MotionDatabase& db, const PreparedTake& truth,
                  const std::vector<PoseFrame>& poses, const std::string& label,
                  const std::vector<std::string>& labels, std::vector<double>* frame_errors);

// The database take read from FILE, or -1 (for leave-one-out).
int DatabaseTakeOf(const MotionDatabase& db, const std::filesystem::path& file);

struct StreamRun {
  std::vector<PoseFrame> poses;
  std::vector<AlertEvent> alerts;
  double compute_s = 0;  // reconstruction only
};
// Streams SENSORS sample by sample through REC as the server does, and the
// surveillance MONITOR (optional) over the same frames and poses. Adds the
// compute time of every sample that completed a pose to FRAME_MS (optional).
StreamRun RunStream(Reconstructor* rec, const SensorTrack& sensors, SurveillanceMonitor* monitor,
                    std::vector<double>* frame_ms);

Result<EvalResult> Evaluate(const MotionDatabase& db, const EvalOptions& options);

}  // namespace posewatch
