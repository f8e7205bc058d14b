// posewatch-db: build, inspect and describe motion databases.
//
//   posewatch-db build DIR...            preprocess, index and write the cache
//   posewatch-db info DIR... [--json]    what a database holds (built if needed)
//   posewatch-db inspect FILE [--frame N] [--positions]

#include <sys/resource.h>

#include <cstdio>
#include <iostream>
#include <map>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/bvh/bvh_reader.h"
#include "common/motion/pose_track.h"
#include "common/skeleton/forward_kinematics.h"
#include "common/util/install_paths.h"
#include "server/database/database_cache.h"

namespace pw = posewatch;
using nlohmann::ordered_json;

namespace {

struct DbOptions {
  std::vector<std::string> folders;
  std::string cache;
  std::string skeletons = posewatch::DefaultSkeletonDir();
  std::string features = "acc";
  pw::DatabaseParams params;
  bool json = false;
};

void AddDbOptions(CLI::App* cmd, DbOptions* o) {
  cmd->add_option("folders", o->folders, "Folders of BVH takes (searched recursively)")->required();
  cmd->add_option("--cache", o->cache,
                  "Cache file (default: a file under ~/.cache/posewatch; '-' for none)");
  cmd->add_option("--skeletons", o->skeletons, "Folder of skeleton mapping files")
      ->capture_default_str();
  cmd->add_option("--rate", o->params.rate, "Database frames per second")->capture_default_str();
  cmd->add_option("--redundant-cm", o->params.redundant_threshold_cm,
                  "Drop frames where no joint moved this far")
      ->capture_default_str();
  cmd->add_option("--clip", o->params.clip_length, "Frames per clip")->capture_default_str();
  cmd->add_option("--sensors", o->params.sensors, "Sensor set: 2, 4, 5, 6u, 6l, 8, 10")
      ->capture_default_str();
  cmd->add_option("--features", o->features, "Feature set: acc, acc+gyro, acc+ori")
      ->capture_default_str();
  cmd->add_option("--window", o->params.feature_window, "Frames per feature (M)")
      ->capture_default_str();
  cmd->add_option("--search-dims", o->params.search_dims,
                  "Principal components searched (0: the raw features)")
      ->capture_default_str();
  cmd->add_option("--trees", o->params.index.trees, "kd-trees in the forest (with --approximate)")
      ->capture_default_str();
  cmd->add_option("--checks", o->params.index.checks,
                  "Leaves visited per query (with --approximate)")
      ->capture_default_str();
  cmd->add_flag("--exact,!--approximate", o->params.index.exact,
                "Exact search (the default: every build finds the same neighbours); "
                "--approximate: a randomised kd-tree forest (--trees, --checks), searched "
                "differently by each build");
  cmd->add_flag("--json", o->json, "Print JSON");
}

double PeakMemoryMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

int Fail(const std::string& message) {
  std::cerr << "posewatch-db: " << message << "\n";
  return 1;
}

int RunDb(const DbOptions& o, bool print_info) {
  pw::DatabaseParams params = o.params;
  pw::Result<pw::FeatureSet> fs = pw::ParseFeatureSet(o.features);
  if (!fs) return Fail(fs.error().message);
  params.features = *fs;
  std::vector<std::filesystem::path> folders(o.folders.begin(), o.folders.end());
  pw::Result<pw::OpenedDatabase> opened = pw::OpenDatabase(folders, params, o.skeletons, o.cache);
  if (!opened) return Fail(opened.error().message);
  const pw::MotionDatabase& db = opened->db;
  if (!opened->rebuild_reason.empty() && !o.json) {
    std::cerr << "posewatch-db: building the database: " << opened->rebuild_reason << "\n";
  }
  if (!opened->save_error.empty()) {
    std::cerr << "posewatch-db: warning: cache not written: " << opened->save_error << "\n";
  }

  std::map<std::string, int> label_frames;
  for (const pw::DatabaseTake& t : db.takes) label_frames[t.label] += t.frame_count;
  int source_frames = 0;
  for (const pw::DatabaseTake& t : db.takes) source_frames += t.source_frames;

  ordered_json j;
  j["folders"] = o.folders;
  j["cache"] = opened->cache_path.string();
  j["from_cache"] = opened->from_cache;
  if (!opened->rebuild_reason.empty()) j["rebuild_reason"] = opened->rebuild_reason;
  j["skeleton"] = db.mapping.name;
  j["skeleton_joints"] = db.skeleton.joints.size();
  j["takes"] = db.takes.size();
  j["source_frames"] = source_frames;
  j["frames"] = db.frame_count;
  j["indexed_frames"] = db.indexed_frames.size();
  j["clips"] = db.clip_start.size();
  j["rate"] = db.params.rate;
  j["clip_length"] = db.params.clip_length;
  j["sensors"] = db.params.sensors;
  j["features"] = pw::FeatureSetName(db.params.features);
  j["feature_dim"] = db.layout.Dimension();
  j["search_dim"] = db.search_dim();
  j["search_variance_kept"] = db.projection.kept_variance;
  j["index"] = db.index.params().Describe();
  j["labels"] = label_frames;
  if (opened->from_cache) {
    j["load_s"] = opened->seconds;
  } else {
    j["build_s"] = opened->seconds;
    j["bvh_load_s"] = opened->timings.load_s;
    j["preprocess_s"] = opened->timings.preprocess_s;
    j["index_s"] = opened->timings.index_s;
  }
  j["database_mb"] = db.MemoryBytes() / 1e6;
  j["peak_memory_mb"] = PeakMemoryMb();

  if (o.json) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  if (!print_info) {
    std::printf("%s %d takes, %d frames -> %s in %.2f s\n", opened->from_cache ? "loaded" : "built",
                static_cast<int>(db.takes.size()), db.frame_count,
                opened->cache_path.string().c_str(), opened->seconds);
    return 0;
  }
  std::printf("skeleton       %s (%zu joints, mapping %s)\n", db.mapping.name.c_str(),
              db.skeleton.joints.size(), db.mapping.file.string().c_str());
  std::printf("takes          %zu\n", db.takes.size());
  std::printf("frames         %d at %.0f Hz (from %d source frames; %zu indexed)\n", db.frame_count,
              db.params.rate, source_frames, db.indexed_frames.size());
  std::printf("clips          %zu of %d frames\n", db.clip_start.size(), db.params.clip_length);
  std::printf(
      "features       set %s, %s, window %d, %d dims, searched as %d components (%.2f%% of "
      "variance)\n",
      db.params.sensors.c_str(), std::string(pw::FeatureSetName(db.params.features)).c_str(),
      db.layout.window, db.layout.Dimension(), db.search_dim(),
      100.0 * db.projection.kept_variance);
  std::printf("index          %s\n", db.index.params().Describe().c_str());
  std::printf("labels        ");
  for (const auto& [label, frames] : label_frames) std::printf(" %s=%d", label.c_str(), frames);
  std::printf("\n");
  if (opened->from_cache) {
    std::printf("loaded         from %s in %.3f s\n", opened->cache_path.string().c_str(),
                opened->seconds);
  } else {
    std::printf("built          in %.3f s (BVH %.3f, preprocessing %.3f, index %.3f)\n",
                opened->seconds, opened->timings.load_s, opened->timings.preprocess_s,
                opened->timings.index_s);
  }
  std::printf("memory         database %.1f MB, process peak %.1f MB\n", db.MemoryBytes() / 1e6,
              PeakMemoryMb());
  return 0;
}

int RunInspect(const std::string& file, int frame, bool positions) {
  pw::Result<pw::Take> take = pw::ReadBvhFile(file);
  if (!take) return Fail(take.error().message);
  if (frame < 0 || frame >= take->frame_count) {
    return Fail(file + ": --frame " + std::to_string(frame) + " is outside 0.." +
                std::to_string(take->frame_count - 1));
  }
  const pw::Skeleton& s = take->skeleton;
  if (!positions) {
    ordered_json j;
    j["file"] = file;
    j["joints"] = s.JointList();
    j["channels"] = s.channel_count;
    j["frames"] = take->frame_count;
    j["frame_time"] = take->frame_time;
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  // Forward kinematics of the one frame, in file units.
  pw::Take one = *take;
  one.frame_count = 1;
  const auto values = take->Frame(frame);
  one.values.assign(values.begin(), values.end());
  const pw::GlobalTrack g = pw::ComputeGlobalTrack(s, pw::ToPoseTrack(one));
  ordered_json j = ordered_json::object();
  for (size_t i = 0; i < s.joints.size(); ++i) {
    if (s.joints[i].is_end_site) continue;
    const glm::dvec3& p = g.positions[i];
    j[s.joints[i].name] = {p.x, p.y, p.z};
  }
  std::cout << j.dump() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posewatch-db: build, inspect and describe motion databases"};
  app.require_subcommand(1);

  DbOptions build_options, info_options;
  CLI::App* build =
      app.add_subcommand("build", "Preprocess and index BVH folders; write the cache");
  AddDbOptions(build, &build_options);
  CLI::App* info = app.add_subcommand("info", "Describe a database (built first when needed)");
  AddDbOptions(info, &info_options);

  std::string file;
  int frame = 0;
  bool positions = false;
  CLI::App* inspect =
      app.add_subcommand("inspect", "Show a BVH file, or one frame's joint positions");
  inspect->add_option("file", file, "BVH file")->required();
  inspect->add_option("--frame", frame, "Frame number (from 0)")->capture_default_str();
  inspect->add_flag("--positions", positions,
                    "Print every joint's world position as JSON, in file units");

  CLI11_PARSE(app, argc, argv);
  if (*build) return RunDb(build_options, false);
  if (*info) return RunDb(info_options, true);
  return RunInspect(file, frame, positions);
}
