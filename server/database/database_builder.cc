#include "server/database/database_builder.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

#include "common/bvh/bvh_reader.h"
#include "common/math/rotation.h"
#include "common/motion/body_kinematics.h"
#include "common/motion/prepared_take.h"
#include "common/sensors/virtual_sensors.h"
#include "common/skeleton/t_pose.h"
#include "server/database/action_labels.h"

namespace posewatch {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// One take's contribution to the database, before concatenation.
struct ProcessedTake {
  DatabaseTake info;
  Skeleton skeleton;
  const SkeletonMapping* mapping = nullptr;  // the one PrepareTake matched
  JointMap joints;
  std::vector<int32_t> kept;  // source frame (at the database rate) of each kept frame
  std::vector<float> frame_time, root_position, root_rotation, root_heading, root_velocity,
      root_height, local_rotations, joint_positions, joint_velocities, joint_accelerations,
      site_velocities, sensors, features;
  std::vector<uint8_t> indexable;  // per kept frame: has a full feature window
  double load_s = 0, preprocess_s = 0;
};

void Push(std::vector<float>* v, const glm::dvec3& x) {
  v->insert(v->end(), {static_cast<float>(x.x), static_cast<float>(x.y), static_cast<float>(x.z)});
}
void Push(std::vector<float>* v, const glm::dquat& q) {
  v->insert(v->end(), {static_cast<float>(q.w), static_cast<float>(q.x), static_cast<float>(q.y),
                       static_cast<float>(q.z)});
}

Result<ProcessedTake> ProcessTake(const std::filesystem::path& file,
                                  const std::vector<SkeletonMapping>& mappings,
                                  const DatabaseParams& params, const FeatureLayout& layout,
                                  const TakeDescriptions& descriptions) {
  ProcessedTake out;
  const auto t0 = Clock::now();
  Result<Take> parsed = ReadBvhFile(file);
  if (!parsed) return parsed.error();
  out.load_s = Seconds(t0);
  const auto t1 = Clock::now();

  Result<PreparedTake> prepared = PrepareTake(*parsed, file.string(), mappings, params.rate);
  if (!prepared) return prepared.error();
  const SkeletonMapping& m = *prepared->mapping;
  const JointMap* joints = &prepared->joints;
  const PoseTrack& track = prepared->track;
  const GlobalTrack& global = prepared->global;

  out.skeleton = prepared->take.skeleton;
  out.mapping = prepared->mapping;
  out.joints = prepared->joints;
  out.info.file = file.string();
  out.info.description = descriptions.Describe(file);
  out.info.label = LabelFromDescription(out.info.description);
  out.info.source_frames = parsed->frame_count;
  out.info.dropped_frames = prepared->dropped_frames;
  out.info.source_rate = 1.0 / parsed->frame_time;

  const SensorTrack sensors = ComputeVirtualSensors(global, params.rate, *joints, m);
  const BodyKinematics kin = ComputeBodyKinematics(global, params.rate, *joints, m);
  out.info.ground_height = kin.ground_height;

  // Thesis 3.1: drop a frame when no joint moved more than the threshold
  // since the last kept frame.
  const double threshold = params.redundant_threshold_cm * 0.01 / m.metres_per_unit;
  int last = -1;
  const int n = track.frame_count;
  const int J = track.joint_count;
  std::vector<float> feature(layout.Dimension());
  for (int f = 0; f < n; ++f) {
    if (last >= 0) {
      double moved = 0;
      for (int j = 0; j < J; ++j) {
        moved = std::max(moved, glm::length(global.Position(f, j) - global.Position(last, j)));
      }
      if (moved < threshold) continue;
    }
    last = f;
    out.kept.push_back(f);
    out.frame_time.push_back(static_cast<float>(f / params.rate));
    Push(&out.root_position, global.Position(f, 0) * m.metres_per_unit);
    Push(&out.root_rotation, global.Rotation(f, 0));
    Push(&out.root_heading, kin.heading[f]);
    Push(&out.root_velocity, kin.root_velocity[f]);
    out.root_height.push_back(static_cast<float>(kin.root_height[f]));
    for (const glm::dquat& q : track.Rotations(f)) Push(&out.local_rotations, q);
    const size_t E = joints->evaluation_joints.size();
    for (size_t e = 0; e < E; ++e) {
      Push(&out.joint_positions, kin.positions[f * E + e]);
      Push(&out.joint_velocities, kin.velocities[f * E + e]);
      Push(&out.joint_accelerations, kin.accelerations[f * E + e]);
    }
    for (int s = 0; s < kSensorSiteCount; ++s) {
      Push(&out.site_velocities, kin.site_velocities[f * kSensorSiteCount + s]);
    }
    for (const SensorReading& r : sensors.frames[f]) {
      Push(&out.sensors, r.accel);
      Push(&out.sensors, r.gyro);
      Push(&out.sensors, r.orientation);
    }
    const bool indexable = f >= layout.window - 1;
    out.indexable.push_back(indexable);
    if (indexable) {
      ComputeTrackFeature(layout, sensors, f, feature);
      out.features.insert(out.features.end(), feature.begin(), feature.end());
    }
  }
  out.info.frame_count = static_cast<int>(out.kept.size());
  out.preprocess_s = Seconds(t1);
  return out;
}

template <class T>
void Append(std::vector<T>* to, const std::vector<T>& from) {
  to->insert(to->end(), from.begin(), from.end());
}

}  // namespace

Result<std::vector<std::filesystem::path>> ListBvhFiles(
    const std::vector<std::filesystem::path>& folders) {
  std::vector<std::filesystem::path> files;
  for (const auto& folder : folders) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(folder, ec)) {
      files.push_back(folder);
      continue;
    }
    if (!std::filesystem::is_directory(folder, ec)) {
      return Error{folder.string() + ": no such file or folder"};
    }
    for (auto it = std::filesystem::recursive_directory_iterator(folder, ec);
         !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
      if (it->is_regular_file() && it->path().extension() == ".bvh") files.push_back(it->path());
    }
    if (ec) return Error{folder.string() + ": " + ec.message()};
  }
  std::sort(files.begin(), files.end());
  files.erase(std::unique(files.begin(), files.end()), files.end());
  return files;
}

Result<MotionDatabase> BuildDatabase(const std::vector<std::filesystem::path>& folders,
                                     const DatabaseParams& params,
                                     const std::vector<SkeletonMapping>& mappings,
                                     BuildTimings* timings) {
  Result<SensorSet> sensors = ParseSensorSet(params.sensors);
  if (!sensors) return sensors.error();
  if (params.rate <= 0 || params.clip_length < 1 || params.feature_window < 1) {
    return Error{"database rate, clip length and feature window must be positive"};
  }
  Result<std::vector<std::filesystem::path>> files = ListBvhFiles(folders);
  if (!files) return files.error();
  if (files->empty()) return Error{"no .bvh files in the database folders"};
  Result<TakeDescriptions> descriptions = TakeDescriptions::Load(folders);
  if (!descriptions) return descriptions.error();

  MotionDatabase db;
  db.params = params;
  db.layout.sensors = *sensors;
  db.layout.set = params.features;
  db.layout.window = params.feature_window;

  // Parse and preprocess takes in parallel; the results keep file order.
  std::vector<Result<ProcessedTake>> results(files->size(), Error{"not processed"});
  const auto t_start = Clock::now();
  std::atomic<size_t> next{0};
  const auto work = [&] {
    for (size_t i = next++; i < files->size(); i = next++) {
      results[i] = ProcessTake((*files)[i], mappings, params, db.layout, *descriptions);
    }
  };
  const unsigned threads =
      std::max(1u, std::min<unsigned>(std::thread::hardware_concurrency(), 16));
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();

  // Split the parallel phase's wall time by what the workers spent on each part.
  const double parallel_s = Seconds(t_start);
  double load_sum = 0, preprocess_sum = 0;
  for (const Result<ProcessedTake>& r : results) {
    if (!r) return r.error();
    load_sum += r->load_s;
    preprocess_sum += r->preprocess_s;
  }
  BuildTimings local;
  local.load_s = parallel_s * load_sum / std::max(load_sum + preprocess_sum, 1e-9);
  local.preprocess_s = parallel_s - local.load_s;
  for (size_t i = 0; i < results.size(); ++i) {
    ProcessedTake& p = results[i].value();
    if (i == 0) {
      db.skeleton = p.skeleton;
      db.mapping = *p.mapping;
      db.joints = p.joints;
    } else if (!p.skeleton.SameHierarchy(db.skeleton)) {
      return Error{
          p.info.file + ": its skeleton differs from " + db.takes.front().file +
          " (a database holds takes of one skeleton); its joints: " + p.skeleton.JointList()};
    }
    p.info.first_frame = db.frame_count;
    int clip_run = 0;  // indexable kept frames since the last clip start
    for (size_t k = 0; k < p.kept.size(); ++k) {
      const int frame = db.frame_count + static_cast<int>(k);
      db.frame_take.push_back(static_cast<int32_t>(db.takes.size()));
      if (!p.indexable[k]) continue;
      db.indexed_frames.push_back(frame);
      if (clip_run % params.clip_length == 0 &&
          p.kept.size() - k >= static_cast<size_t>(params.clip_length)) {
        db.clip_start.push_back(frame);
      }
      ++clip_run;
    }
    db.frame_count += p.info.frame_count;
    Append(&db.frame_time, p.frame_time);
    Append(&db.root_position, p.root_position);
    Append(&db.root_rotation, p.root_rotation);
    Append(&db.root_heading, p.root_heading);
    Append(&db.root_velocity, p.root_velocity);
    Append(&db.root_height, p.root_height);
    Append(&db.local_rotations, p.local_rotations);
    Append(&db.joint_positions, p.joint_positions);
    Append(&db.joint_velocities, p.joint_velocities);
    Append(&db.joint_accelerations, p.joint_accelerations);
    Append(&db.site_velocities, p.site_velocities);
    Append(&db.sensors, p.sensors);
    Append(&db.features, p.features);
    db.takes.push_back(std::move(p.info));
    p = ProcessedTake{};  // release the take's memory as we go
  }
  const auto t_index = Clock::now();
  const size_t rows = db.indexed_frames.size();
  if (rows == 0) return Error{"the database takes are too short to give any feature window"};
  db.projection =
      PcaProjection::Fit(db.features.data(), rows, db.layout.Dimension(), params.search_dims);
  if (!db.projection.identity()) {
    std::vector<float> projected(rows * db.search_dim());
    const size_t in = db.layout.Dimension(), out = db.search_dim();
    for (size_t r = 0; r < rows; ++r) {
      db.projection.Apply(std::span(db.features.data() + r * in, in),
                          std::span(projected.data() + r * out, out));
    }
    db.features = std::move(projected);
  }
  if (Status s = BuildIndex(&db); !s) return s.error();
  ComputeMeanPoseAndTPose(&db);
  local.index_s = Seconds(t_index);
  if (timings != nullptr) *timings = local;
  return db;
}

Status BuildIndex(MotionDatabase* db) {
  if (Status s = db->index.Build(db->features.data(), db->indexed_frames.size(),
                                 static_cast<size_t>(db->search_dim()), db->params.index);
      !s) {
    return s;
  }
  return BuildClipIndex(db);
}

Status BuildClipIndex(MotionDatabase* db) {
  const size_t dim = static_cast<size_t>(db->search_dim());
  db->row_of_frame.assign(db->frame_count, -1);
  for (size_t r = 0; r < db->indexed_frames.size(); ++r) {
    db->row_of_frame[db->indexed_frames[r]] = static_cast<int32_t>(r);
  }
  db->clip_features.clear();
  for (int32_t start : db->clip_start) {
    const float* row = db->FeatureRow(start);
    db->clip_features.insert(db->clip_features.end(), row, row + dim);
  }
  if (db->clip_start.empty()) return Error{"the database has no clip (takes shorter than a clip)"};
  // Few rows: search them exactly.
  IndexParams exact;
  exact.exact = true;
  return db->clip_index.Build(db->clip_features.data(), db->clip_start.size(), dim, exact);
}

void ComputeMeanPoseAndTPose(MotionDatabase* db) {
  const int J = db->joint_count();
  PoseAverage mean;
  std::vector<glm::dquat> pose(J);
  db->mean_height = 0;
  for (int f = 0; f < db->frame_count; ++f) {
    for (int j = 0; j < J; ++j) pose[j] = db->LocalRotation(f, j);
    pose[0] = glm::inverse(db->Quat(db->root_heading, f)) * pose[0];
    mean.Add(pose);
    db->mean_height += db->root_height[f];
  }
  db->mean_pose = mean.Mean();
  if (db->frame_count > 0) db->mean_height /= db->frame_count;
  Result<std::vector<glm::dquat>> t_pose =
      MakeTPose(db->skeleton, db->joints.humanoid, db->mean_pose, db->mapping.up);
  db->t_pose = t_pose ? std::move(*t_pose) : std::vector<glm::dquat>();
  db->t_pose_error = t_pose ? "" : t_pose.error().message;
}

}  // namespace posewatch
