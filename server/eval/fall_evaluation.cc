#include "server/eval/fall_evaluation.h"

#include <glm/gtc/constants.hpp>

#include "common/motion/body_kinematics.h"
#include "common/motion/prepared_take.h"
#include "server/database/database_builder.h"

namespace posewatch {

Result<FallReport> EvaluateFalls(const MotionDatabase& db, const FallEvalOptions& options) {
  Result<std::vector<std::filesystem::path>> files = ListBvhFiles(options.tests);
  if (!files) return files.error();
  if (files->empty()) return Error{"no .bvh takes to make falls from"};
  Result<std::vector<SkeletonMapping>> mappings = LoadMappings(db.mapping.file.parent_path());
  if (!mappings) return mappings.error();
  FallReport report;
  double time_sum = 0;
  for (const auto& file : *files) {
    Result<PreparedTake> live = PrepareTake(file, *mappings, options.rate);
    if (!live) return live.error();
    if (!live->take.skeleton.SameHierarchy(db.skeleton)) {
      return Error{file.string() + ": its skeleton differs from the database's"};
    }
    const SkeletonMapping& mapping = *live->mapping;
    const double seconds = live->track.frame_count / options.rate;
    const double start = std::max(0.0, std::min(seconds * options.start_fraction, seconds - 0.1));
    const int start_frame = static_cast<int>(start * options.rate);
    // The floor under the body at the start, and the way it faces.
    double ground = 1e300;
    for (int j = 0; j < live->global.joint_count; ++j) {
      ground = std::min(ground, glm::dot(live->global.Position(start_frame, j), mapping.up));
    }
    const glm::dvec3 facing =
        FacingDirection(live->global.Position(start_frame, live->joints.left_hip),
                        live->global.Position(start_frame, live->joints.right_hip), mapping.up);
    ReconstructorOptions ro = options.reconstructor;
    ro.exclude_take = DatabaseTakeOf(db, file);
    for (double direction : options.directions_deg) {
      for (double duration : options.durations_s) {
        FallSpec spec;
        spec.start = start;
        spec.duration = duration;
        spec.direction = glm::angleAxis(direction * glm::pi<double>() / 180.0, mapping.up) * facing;
        const PoseTrack fallen = SimulateFall(live->track, spec, mapping.up, ground);
        const GlobalTrack global = ComputeGlobalTrack(live->take.skeleton, fallen);
        SensorTrack sensors = ComputeVirtualSensors(global, options.rate, live->joints, mapping);
        const std::string name = file.filename().string() + "/fall-" +
                                 std::to_string(static_cast<int>(direction)) + "-" +
                                 std::to_string(static_cast<int>(duration * 1000));
        ApplyNoise(options.noise, TakeNoiseSeed(options.seed, name), mapping.up, &sensors);
        Result<std::unique_ptr<Reconstructor>> rec = Reconstructor::Create(db, ro);
        if (!rec) return rec.error();
        SurveillanceMonitor monitor(options.alert_rules, (*rec)->labels());
        const StreamRun run = RunStream(rec->get(), sensors, &monitor, nullptr);

        FallTrial t;
        t.take = file.string();
        t.direction_deg = direction;
        t.duration_s = duration;
        t.start_s = start_frame / options.rate;
        t.impact_s = t.start_s + duration;
        for (const AlertEvent& a : run.alerts) {
          if (a.kind != "fall") continue;
          if (a.time < t.start_s) {
            ++t.early_alarms;
          } else if (!t.detected && a.time <= t.impact_s + options.detect_within_s) {
            t.detected = true;
            t.alert_s = a.time;
            t.time_to_alert_s = a.time - t.impact_s;
            for (const auto& [key, value] : a.evidence) {
              if (key == "confirmed_by_pose") t.confirmed_by_pose = value > 0;
            }
          }
        }
        report.early_alarms += t.early_alarms;
        if (t.detected) {
          ++report.detected;
          time_sum += t.time_to_alert_s;
          report.max_time_to_alert_s = std::max(report.max_time_to_alert_s, t.time_to_alert_s);
        } else {
          ++report.missed;
        }
        report.trials.push_back(t);
      }
    }
  }
  report.mean_time_to_alert_s = report.detected ? time_sum / report.detected : 0;
  return report;
}

}  // namespace posewatch
