// posewatch-eval: the streaming reconstruction run offline over ground-truth
// takes, scored as shared/docs/evaluation-protocol.md defines.

#include <cstdio>
#include <fstream>
#include <iostream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/util/install_paths.h"
#include "server/database/database_cache.h"
#include "server/eval/evaluation.h"

namespace pw = posewatch;
using nlohmann::ordered_json;

namespace {

int Fail(const std::string& message) {
  std::cerr << "posewatch-eval: " << message << "\n";
  return 1;
}

void PutMetrics(const pw::Metrics& m, const std::vector<std::string>& joints, ordered_json* j) {
  (*j)["mean_joint_error_cm"] = m.mean_joint_error_cm;
  (*j)["p90_joint_error_cm"] = m.p90_joint_error_cm;
  (*j)["mean_angle_error_deg"] = m.mean_angle_error_deg;
  (*j)["root_height_error_cm"] = m.root_height_error_cm;
  (*j)["jitter"] = m.jitter;
  (*j)["jitter_gt"] = m.jitter_gt;
  (*j)["action_accuracy"] = m.action_accuracy;
  for (size_t e = 0; e < m.per_joint_cm.size() && e < joints.size(); ++e) {
    (*j)["per_joint_cm"][joints[e]] = m.per_joint_cm[e];
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posewatch-eval: reconstruction quality and speed on ground-truth takes"};
  std::vector<std::string> db_dirs, tests;
  std::string method = "ciolng", sensors = "5", features = "acc+ori", noise = "wiimote";
  std::string json_path, out_dir, cache, skeletons = posewatch::DefaultSkeletonDir();
  double rate = 100;
  uint64_t seed = 1;
  pw::ReconstructorOptions ro;
  bool no_filter = false, no_contact = false, no_energy = false;
  app.add_option("--db", db_dirs, "Database takes (BVH files, recursively)")->required();
  app.add_option("--test", tests, "Ground-truth takes (files or folders)")->required();
  app.add_option("--method", method, "mean-pose, knn, olng or ciolng")->capture_default_str();
  app.add_option("--sensors", sensors, "Sensor set: 2, 4, 5, 6u, 6l, 8, 10")->capture_default_str();
  app.add_option("--features", features, "acc, acc+gyro or acc+ori")->capture_default_str();
  app.add_option("--noise", noise, "none, thesis or wiimote")->capture_default_str();
  app.add_option("--rate", rate, "Sensor rate (Hz)")->capture_default_str();
  app.add_option("--seed", seed, "Noise seed")->capture_default_str();
  app.add_option("--json", json_path, "Write the results as JSON");
  app.add_option("--out", out_dir, "Write one reconstructed BVH per test take");
  app.add_option("--cache", cache, "Database cache file ('-' for none)");
  app.add_option("--skeletons", skeletons, "Folder of skeleton mapping files")
      ->capture_default_str();
  app.add_option("--k", ro.k, "Nearest neighbours per frame")->capture_default_str();
  app.add_option("--candidates", ro.candidates, "Candidates blended")->capture_default_str();
  app.add_flag("--no-filter", no_filter, "Without the temporal filter");
  bool per_joint = false;
  app.add_flag("--per-joint", per_joint, "Also print the mean error of each evaluation joint");
  app.add_option("--w-control", ro.energy.control, "Energy weight: control term")
      ->capture_default_str();
  app.add_option("--w-prior", ro.energy.prior, "Energy weight: prior terms")->capture_default_str();
  app.add_option("--w-pose", ro.energy.pose, "Energy weight: pose prior")->capture_default_str();
  app.add_option("--w-motion", ro.energy.motion, "Energy weight: motion prior")
      ->capture_default_str();
  app.add_option("--w-smooth", ro.energy.smooth, "Energy weight: smoothness prior")
      ->capture_default_str();
  app.add_option("--w-orientation", ro.energy.orientation, "Energy weight: orientation term")
      ->capture_default_str();
  app.add_option("--w-tilt", ro.energy.tilt, "Energy weight: tilt term")->capture_default_str();
  app.add_option(
         "--follow-gain", ro.follow_gain,
         "Motion-field step: fraction of the way to the candidates' blend per frame (1 with "
         "--follow-full-gap 0: the plain blend)")
      ->capture_default_str();
  app.add_option("--follow-full-gap", ro.follow_full_gap_deg,
                 "Motion-field step: a joint's gap to the blend (degrees) under which it is "
                 "closed more slowly, in proportion (0: the same gain at any gap)")
      ->capture_default_str();
  app.add_option("--follow-height-gain", ro.follow_height_gain, "The same for the root's height")
      ->capture_default_str();
  app.add_option("--follow-root-gain", ro.follow_root_gain,
                 "Fraction of the way the heading and the root's horizontal velocity move to "
                 "what the remotes and candidates give, per frame (1: at once)")
      ->capture_default_str();
  app.add_option("--energy-iterations", ro.energy_iterations, "Solver iterations per frame")
      ->capture_default_str();
  app.add_flag("--no-foot-contact", no_contact, "Without the foot-contact cleanup");
  app.add_flag("--no-energy", no_energy, "ciolng without the energy minimisation (blending only)");
  CLI11_PARSE(app, argc, argv);

  pw::Result<pw::Method> m = pw::ParseMethod(method);
  if (!m) return Fail(m.error().message);
  ro.method = *m;
  ro.temporal_filter = !no_filter;
  ro.foot_contact = !no_contact;
  ro.ciolng_energy = !no_energy;
  pw::Result<pw::FeatureSet> fs = pw::ParseFeatureSet(features);
  if (!fs) return Fail(fs.error().message);
  pw::Result<pw::NoiseModel> nm = pw::ParseNoiseModel(noise);
  if (!nm) return Fail(nm.error().message);
  pw::Result<pw::SensorSet> set = pw::ParseSensorSet(sensors);
  if (!set) return Fail(set.error().message);
  if (!(rate > 0)) return Fail("--rate must be positive");
  for (const std::string& t : tests) {
    if (!std::filesystem::exists(t)) return Fail(t + ": no such file or folder");
  }

  pw::DatabaseParams params;
  params.sensors = sensors;
  params.features = *fs;
  std::vector<std::filesystem::path> folders(db_dirs.begin(), db_dirs.end());
  pw::Result<pw::OpenedDatabase> opened = pw::OpenDatabase(folders, params, skeletons, cache);
  if (!opened) return Fail(opened.error().message);
  const pw::MotionDatabase& db = opened->db;

  pw::EvalOptions eo;
  eo.db_folders = folders;
  eo.tests.assign(tests.begin(), tests.end());
  eo.reconstructor = ro;
  eo.noise = *nm;
  eo.rate = rate;
  eo.seed = seed;
  eo.out_dir = out_dir;
  pw::Result<pw::EvalResult> r = pw::Evaluate(db, eo);
  if (!r) return Fail(r.error().message);

  int left_out = 0;
  for (const pw::TakeResult& t : r->takes) left_out += t.left_out;
  std::printf("method %s, sensors %s, features %s, noise %s, rate %g Hz, seed %llu\n",
              method.c_str(), sensors.c_str(), features.c_str(), noise.c_str(), rate,
              static_cast<unsigned long long>(seed));
  std::printf("noise model: %s\n", pw::DescribeNoiseModel(*nm).c_str());
  std::printf(
      "database: %d frames, %zu takes (%s)%s\n", db.frame_count, db.takes.size(),
      opened->from_cache ? "from cache" : "built",
      left_out > 0
          ? "; leave-one-out: each test take found in the database was left out of its own search"
          : "");
  std::printf("%-48s %6s %8s %8s %8s %8s %8s %8s %7s\n", "take", "frames", "err_cm", "p90_cm",
              "ang_deg", "root_cm", "jitter", "jit_gt", "action");
  const auto row = [](const std::string& name, int frames, const pw::Metrics& x) {
    std::printf("%-48s %6d %8.2f %8.2f %8.2f %8.2f %8.1f %8.1f %7.3f\n",
                name.substr(name.size() > 48 ? name.size() - 48 : 0).c_str(), frames,
                x.mean_joint_error_cm, x.p90_joint_error_cm, x.mean_angle_error_deg,
                x.root_height_error_cm, x.jitter, x.jitter_gt, x.action_accuracy);
  };
  for (const pw::TakeResult& t : r->takes) row(t.file, t.frames, t.metrics);
  row("all", r->test_frames, r->total);
  for (const pw::TakeResult& t : r->takes) {
    for (const pw::AlertEvent& a : t.alerts) {
      std::printf("alert %s (%s) at %.2f s in %s: %s\n", a.kind.c_str(),
                  std::string(pw::SeverityName(a.severity)).c_str(), a.time, t.file.c_str(),
                  a.message.c_str());
    }
  }
  if (per_joint) {
    std::printf("\n%-20s %8s\n", "joint", "err_cm");
    for (size_t e = 0; e < r->joint_names.size(); ++e) {
      std::printf("%-20s %8.2f\n", r->joint_names[e].c_str(), r->total.per_joint_cm[e]);
    }
  }
  std::printf(
      "%.0f frames/s on one core, per frame p50 %.3f ms, p99 %.3f ms; filter latency %d frames "
      "(%.0f ms)\n",
      r->frames_per_second, r->p50_frame_ms, r->p99_frame_ms, r->latency_frames,
      1e3 * r->latency_frames / db.params.rate);

  if (!json_path.empty()) {
    ordered_json j;
    j["method"] = method;
    j["sensors"] = sensors;
    j["features"] = features;
    j["noise"] = noise;
    j["rate"] = rate;
    j["seed"] = seed;
    j["db_frames"] = db.frame_count;
    j["test_frames"] = r->test_frames;
    PutMetrics(r->total, r->joint_names, &j);
    j["frames_per_second"] = r->frames_per_second;
    j["index_build_s"] = opened->from_cache ? opened->seconds : opened->timings.index_s;
    j["p50_frame_ms"] = r->p50_frame_ms;
    j["p99_frame_ms"] = r->p99_frame_ms;
    j["latency_frames"] = r->latency_frames;
    j["latency_s"] = r->latency_frames / db.params.rate;
    j["leave_one_out"] = left_out > 0;
    ordered_json takes = ordered_json::array();
    for (const pw::TakeResult& t : r->takes) {
      ordered_json tj;
      tj["file"] = t.file;
      tj["frames"] = t.frames;
      tj["label"] = t.label;
      PutMetrics(t.metrics, r->joint_names, &tj);
      tj["frames_per_second"] = t.frames_per_second;
      tj["left_out"] = t.left_out;
      ordered_json alerts = ordered_json::array();
      for (const pw::AlertEvent& a : t.alerts) {
        // What raised it too: a false alarm on a take is found by its evidence.
        ordered_json evidence = ordered_json::object();
        for (const auto& [name, value] : a.evidence) evidence[name] = value;
        alerts.push_back({{"kind", a.kind},
                          {"t", a.time},
                          {"severity", pw::SeverityName(a.severity)},
                          {"message", a.message},
                          {"evidence", evidence}});
      }
      tj["alerts"] = alerts;
      takes.push_back(tj);
    }
    j["takes"] = takes;
    std::ofstream out(json_path);
    out << j.dump(2) << "\n";
    if (!out) return Fail(json_path + ": cannot write");
  }
  return 0;
}
