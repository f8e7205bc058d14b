// posewatch-falls: the fall alert on falls made from real takes.
//
//   posewatch-falls --db DIR --test PATH [--test PATH ...] [--json FILE]
//
// Each take topples (from half-way through) in 4 directions at 3 speeds, its
// five remotes go through the `wiimote` noise model, the reconstruction and
// the live alert rules; the table says which falls were detected and how
// soon after the impact.

#include <cstdio>
#include <fstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "server/database/database_cache.h"
#include "server/eval/fall_evaluation.h"

namespace pw = posewatch;

int main(int argc, char** argv) {
  CLI::App app{"posewatch-falls: fall detection on simulated falls"};
  std::vector<std::string> db_dirs, tests;
  std::string json_path, cache, skeletons = POSEWATCH_SKELETON_DIR, method = "ciolng";
  pw::FallEvalOptions o;
  app.add_option("--db", db_dirs, "Database takes")->required();
  app.add_option("--test", tests, "Takes to make falls from (files or folders)")->required();
  app.add_option("--directions", o.directions_deg, "Fall directions, degrees from facing")
      ->capture_default_str();
  app.add_option("--durations", o.durations_s, "Seconds from upright to the floor")
      ->capture_default_str();
  app.add_option("--method", method)->capture_default_str();
  app.add_option("--seed", o.seed)->capture_default_str();
  app.add_option("--json", json_path);
  app.add_option("--cache", cache);
  app.add_option("--skeletons", skeletons)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  auto fail = [](const std::string& m) {
    std::fprintf(stderr, "posewatch-falls: %s\n", m.c_str());
    return 1;
  };
  pw::Result<pw::Method> m = pw::ParseMethod(method);
  if (!m) return fail(m.error().message);
  o.reconstructor.method = *m;
  o.tests.assign(tests.begin(), tests.end());
  pw::DatabaseParams params;
  params.features = pw::FeatureSet::kAccOri;
  std::vector<std::filesystem::path> folders(db_dirs.begin(), db_dirs.end());
  pw::Result<pw::OpenedDatabase> db = pw::OpenDatabase(folders, params, skeletons, cache);
  if (!db) return fail(db.error().message);
  pw::Result<pw::FallReport> r = pw::EvaluateFalls(db->db, o);
  if (!r) return fail(r.error().message);

  std::printf("%-28s %6s %6s %9s %14s %10s %6s\n", "take", "dir", "dur s", "detected",
              "after impact s", "confirmed", "early");
  for (const pw::FallTrial& t : r->trials) {
    std::printf("%-28s %6.0f %6.1f %9s %14.2f %10s %6d\n",
                std::filesystem::path(t.take).filename().string().c_str(), t.direction_deg,
                t.duration_s, t.detected ? "yes" : "MISSED", t.time_to_alert_s,
                t.confirmed_by_pose ? "yes" : "no", t.early_alarms);
  }
  std::printf(
      "detected %d of %zu, missed %d, early (false) alarms %d, time to alert after the "
      "impact: mean %.2f s, max %.2f s\n",
      r->detected, r->trials.size(), r->missed, r->early_alarms, r->mean_time_to_alert_s,
      r->max_time_to_alert_s);
  if (!json_path.empty()) {
    nlohmann::ordered_json j;
    j["detected"] = r->detected;
    j["missed"] = r->missed;
    j["early_alarms"] = r->early_alarms;
    j["mean_time_to_alert_s"] = r->mean_time_to_alert_s;
    j["max_time_to_alert_s"] = r->max_time_to_alert_s;
    for (const pw::FallTrial& t : r->trials) {
      j["trials"].push_back({{"take", t.take},
                             {"direction_deg", t.direction_deg},
                             {"duration_s", t.duration_s},
                             {"start_s", t.start_s},
                             {"impact_s", t.impact_s},
                             {"detected", t.detected},
                             {"alert_s", t.alert_s},
                             {"time_to_alert_s", t.time_to_alert_s},
                             {"confirmed_by_pose", t.confirmed_by_pose},
                             {"early_alarms", t.early_alarms}});
    }
    std::ofstream(json_path) << j.dump(2) << "\n";
  }
  return 0;
}
