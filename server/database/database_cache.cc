#include "server/database/database_cache.h"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>

#include <xxhash.h>

#include "common/util/binary_io.h"
#include "common/util/file_io.h"
#include "server/database/action_labels.h"

namespace posewatch {
namespace {

constexpr char kMagic[8] = {'P', 'W', 'D', 'B', 'C', 'A', 'C', 'H'};
constexpr size_t kHeaderSize = sizeof(kMagic) + sizeof(uint32_t) + 2 * sizeof(uint64_t);

Result<SourceFile> Stat(const std::filesystem::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return Error{path.string() + ": " + std::strerror(errno)};
  return SourceFile{std::filesystem::absolute(path).lexically_normal().string(),
                    static_cast<uint64_t>(st.st_size),
                    static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec};
}

// The payload's fields, in order; one function serves writing and reading so
// the two cannot drift apart. DB is const when writing.
template <class Io, class Db>
bool Fields(Io& io, Db& db) {
  // Narrow integers travel as int32; assigned back only when reading.
  const auto i32 = [&io](auto& member) {
    int32_t v = static_cast<int32_t>(member);
    if (!io(v)) return false;
    if constexpr (Io::kReading) member = static_cast<std::remove_reference_t<decltype(member)>>(v);
    return true;
  };
  auto& s = db.skeleton;
  uint64_t joints = s.joints.size();
  if (!io(joints)) return false;
  if constexpr (Io::kReading) {
    if (joints > 100000) return false;
    s.joints.resize(joints);
  }
  for (auto& j : s.joints) {
    if (!io(j.name) || !i32(j.parent) || !i32(j.first_channel) || !i32(j.is_end_site) ||
        !io(j.offset.x) || !io(j.offset.y) || !io(j.offset.z) || !io(j.channels)) {
      return false;
    }
  }
  if (!i32(s.channel_count) || !io(db.mapping.name)) return false;
  uint64_t takes = db.takes.size();
  if (!io(takes)) return false;
  if constexpr (Io::kReading) {
    if (takes > 10000000) return false;
    db.takes.resize(takes);
  }
  for (auto& t : db.takes) {
    if (!io(t.file) || !io(t.description) || !io(t.label) || !i32(t.first_frame) ||
        !i32(t.frame_count) || !i32(t.source_frames) || !i32(t.dropped_frames) ||
        !io(t.source_rate) || !io(t.ground_height)) {
      return false;
    }
  }
  return i32(db.frame_count) && io(db.frame_take) && io(db.frame_time) && io(db.root_position) &&
         io(db.root_rotation) && io(db.root_heading) && io(db.root_velocity) &&
         io(db.root_height) && io(db.local_rotations) && io(db.joint_positions) &&
         io(db.joint_velocities) && io(db.joint_accelerations) && io(db.site_velocities) &&
         io(db.sensors) && io(db.clip_start) && io(db.indexed_frames) && io(db.features) &&
         i32(db.projection.input_dim) && i32(db.projection.output_dim) &&
         io(db.projection.kept_variance) && io(db.projection.mean) && io(db.projection.basis);
}

struct Writer {
  static constexpr bool kReading = false;
  BinaryWriter w;
  template <class T>
  bool operator()(const T& v) {
    if constexpr (std::is_same_v<T, std::string>) {
      w.PutString(v);
    } else if constexpr (requires {
                           v.data();
                           v.size();
                         }) {
      w.PutVector(v);
    } else {
      w.Put(v);
    }
    return true;
  }
};

struct Reader {
  static constexpr bool kReading = true;
  BinaryReader r;
  template <class T>
  bool operator()(T& v) {
    if constexpr (std::is_same_v<T, std::string>) {
      return r.GetString(&v);
    } else if constexpr (requires {
                           v.data();
                           v.size();
                         }) {
      return r.GetVector(&v);
    } else {
      return r.Get(&v);
    }
  }
};

// Sizes the per-frame arrays must have; a cache that disagrees is corrupt.
bool Consistent(const MotionDatabase& db) {
  const size_t f = static_cast<size_t>(db.frame_count);
  const size_t J = db.skeleton.joints.size();
  const size_t E = db.joints.evaluation_joints.size();
  const size_t rows = db.indexed_frames.size();
  const size_t dim = static_cast<size_t>(db.search_dim());
  const PcaProjection& p = db.projection;
  const size_t in = static_cast<size_t>(db.layout.Dimension());
  bool ok =
      p.input_dim == db.layout.Dimension() && p.output_dim > 0 &&
      (p.basis.empty() ? p.output_dim == p.input_dim
                       : p.mean.size() == in && p.basis.size() == in * p.output_dim) &&
      db.frame_take.size() == f && db.frame_time.size() == f && db.root_position.size() == 3 * f &&
      db.root_rotation.size() == 4 * f && db.root_heading.size() == 4 * f &&
      db.root_velocity.size() == 3 * f && db.root_height.size() == f &&
      db.local_rotations.size() == 4 * J * f && db.joint_positions.size() == 3 * E * f &&
      db.joint_velocities.size() == 3 * E * f && db.joint_accelerations.size() == 3 * E * f &&
      db.site_velocities.size() == 3 * kSensorSiteCount * f &&
      db.sensors.size() == kSensorFloats * kSensorSiteCount * f && db.features.size() == rows * dim;
  for (int32_t x : db.frame_take) ok = ok && x >= 0 && static_cast<size_t>(x) < db.takes.size();
  for (int32_t x : db.indexed_frames) ok = ok && x >= 0 && static_cast<size_t>(x) < f;
  for (int32_t x : db.clip_start) ok = ok && x >= 0 && static_cast<size_t>(x) < f;
  return ok;
}

}  // namespace

Result<SourceManifest> SourceManifest::Scan(const std::vector<std::filesystem::path>& folders,
                                            const std::filesystem::path& mapping_dir) {
  SourceManifest m;
  Result<std::vector<std::filesystem::path>> bvh = ListBvhFiles(folders);
  if (!bvh) return bvh.error();
  Result<TakeDescriptions> descriptions = TakeDescriptions::Load(folders);
  if (!descriptions) return descriptions.error();
  std::vector<std::filesystem::path> all = *bvh;
  all.insert(all.end(), descriptions->files().begin(), descriptions->files().end());
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(mapping_dir, ec)) {
    if (e.path().extension() == ".toml") all.push_back(e.path());
  }
  std::sort(all.begin() + static_cast<long>(bvh->size()), all.end());
  for (const auto& p : all) {
    Result<SourceFile> f = Stat(p);
    if (!f) return f.error();
    m.files.push_back(*f);
  }
  return m;
}

Status SaveDatabaseCache(const MotionDatabase& db, const SourceManifest& sources,
                         const std::filesystem::path& path) {
  Result<std::string> index = db.index.Serialize();
  if (!index) return index.error();
  Writer payload;
  payload(db.params.Key());
  payload.w.Put<uint64_t>(sources.files.size());
  for (const SourceFile& f : sources.files) {
    payload(f.path);
    payload(f.size);
    payload(f.mtime_ns);
  }
  Fields(payload, db);
  payload.w.PutString(*index);

  BinaryWriter file;
  file.PutBytes(std::string_view(kMagic, sizeof(kMagic)));
  file.Put<uint32_t>(kDatabaseCacheVersion);
  file.Put<uint64_t>(payload.w.size());
  file.Put<uint64_t>(XXH3_64bits(payload.w.bytes().data(), payload.w.size()));
  file.PutBytes(payload.w.bytes());
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  return WriteFileAtomically(path, file.bytes());
}

Result<MotionDatabase> LoadDatabaseCache(const std::filesystem::path& path,
                                         const SourceManifest& sources,
                                         const DatabaseParams& params,
                                         const std::vector<SkeletonMapping>& mappings) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Error{"no cache at " + path.string()};
  Result<std::string> bytes = ReadFile(path);
  if (!bytes) return bytes.error();
  const std::string where = path.string() + ": ";
  BinaryReader header(*bytes);
  std::string_view magic;
  uint32_t version = 0;
  uint64_t size = 0, checksum = 0;
  if (!header.GetBytes(sizeof(kMagic), &magic) ||
      magic != std::string_view(kMagic, sizeof(kMagic))) {
    return Error{where + "not a posewatch database cache"};
  }
  if (!header.Get(&version) || version != kDatabaseCacheVersion) {
    return Error{where + "cache format version " + std::to_string(version) + ", this build reads " +
                 std::to_string(kDatabaseCacheVersion)};
  }
  if (!header.Get(&size) || !header.Get(&checksum) || size != header.remaining()) {
    return Error{where + "truncated (header says " + std::to_string(size) + " payload bytes, " +
                 std::to_string(header.remaining()) + " present)"};
  }
  const std::string_view payload = std::string_view(*bytes).substr(kHeaderSize);
  if (XXH3_64bits(payload.data(), payload.size()) != checksum) {
    return Error{where + "checksum mismatch (corrupt)"};
  }
  Reader in{BinaryReader(payload)};
  std::string key;
  uint64_t file_count = 0;
  if (!in(key) || !in(file_count)) return Error{where + "corrupt: " + in.r.failure()};
  if (key != params.Key()) return Error{where + "built with other parameters (" + key + ")"};
  std::vector<SourceFile> files;
  for (uint64_t i = 0; i < file_count; ++i) {
    SourceFile f;
    if (!in(f.path) || !in(f.size) || !in(f.mtime_ns))
      return Error{where + "corrupt: " + in.r.failure()};
    files.push_back(std::move(f));
  }
  if (files != sources.files) {
    for (size_t i = 0; i < std::max(files.size(), sources.files.size()); ++i) {
      if (i >= files.size()) return Error{where + "stale: new file " + sources.files[i].path};
      if (i >= sources.files.size() || files[i].path != sources.files[i].path) {
        return Error{where + "stale: the set of source files changed (" + files[i].path + ")"};
      }
      if (!(files[i] == sources.files[i]))
        return Error{where + "stale: " + files[i].path + " changed"};
    }
  }
  MotionDatabase db;
  db.params = params;
  std::string index_bytes;
  if (!Fields(in, db) || !in(index_bytes) || in.r.remaining() != 0) {
    return Error{where + "corrupt: " + (in.r.failed() ? in.r.failure() : "bad field")};
  }
  Result<const SkeletonMapping*> mapping = FindMapping(mappings, db.skeleton, path.string());
  if (!mapping) return mapping.error();
  if ((*mapping)->name != db.mapping.name) return Error{where + "stale: skeleton mapping changed"};
  db.mapping = **mapping;
  Result<JointMap> joints = ResolveMapping(db.mapping, db.skeleton);
  if (!joints) return joints.error();
  db.joints = *joints;
  Result<SensorSet> sensors = ParseSensorSet(params.sensors);
  if (!sensors) return sensors.error();
  db.layout.sensors = *sensors;
  db.layout.set = params.features;
  db.layout.window = params.feature_window;
  if (!Consistent(db)) return Error{where + "corrupt: array sizes disagree"};
  if (Status s = db.index.Deserialize(index_bytes, db.features.data(), db.indexed_frames.size(),
                                      static_cast<size_t>(db.search_dim()), params.index);
      !s) {
    return Error{where + s.error().message};
  }
  if (Status s = BuildClipIndex(&db); !s) return Error{where + s.error().message};
  ComputeMeanPoseAndTPose(&db);
  return db;
}

std::filesystem::path DefaultCachePath(const std::vector<std::filesystem::path>& folders,
                                       const DatabaseParams& params) {
  std::filesystem::path dir;
  if (const char* d = std::getenv("POSEWATCH_CACHE_DIR"); d != nullptr && *d) {
    dir = d;
  } else if (const char* x = std::getenv("XDG_CACHE_HOME"); x != nullptr && *x) {
    dir = std::filesystem::path(x) / "posewatch";
  } else if (const char* h = std::getenv("HOME"); h != nullptr && *h) {
    dir = std::filesystem::path(h) / ".cache" / "posewatch";
  } else {
    dir = std::filesystem::temp_directory_path() / "posewatch";
  }
  std::string key = params.Key();
  for (const auto& f : folders)
    key += "|" + std::filesystem::absolute(f).lexically_normal().string();
  char name[32];
  std::snprintf(name, sizeof(name), "%016llx.pwdb",
                static_cast<unsigned long long>(XXH3_64bits(key.data(), key.size())));
  return dir / name;
}

Result<OpenedDatabase> OpenDatabase(const std::vector<std::filesystem::path>& folders,
                                    const DatabaseParams& params,
                                    const std::filesystem::path& mapping_dir,
                                    std::filesystem::path cache_path) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  Result<std::vector<SkeletonMapping>> mappings = LoadMappings(mapping_dir);
  if (!mappings) return mappings.error();
  const bool use_cache = cache_path != "-";
  if (cache_path.empty()) cache_path = DefaultCachePath(folders, params);
  Result<SourceManifest> sources = SourceManifest::Scan(folders, mapping_dir);
  if (!sources) return sources.error();

  OpenedDatabase out;
  out.cache_path = use_cache ? cache_path : std::filesystem::path();
  if (use_cache) {
    Result<MotionDatabase> cached = LoadDatabaseCache(cache_path, *sources, params, *mappings);
    if (cached) {
      out.db = std::move(cached).value();
      out.from_cache = true;
      out.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
      return out;
    }
    out.rebuild_reason = cached.error().message;
  }
  Result<MotionDatabase> built = BuildDatabase(folders, params, *mappings, &out.timings);
  if (!built) return built.error();
  out.db = std::move(built).value();
  out.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  if (use_cache) {
    if (Status s = SaveDatabaseCache(out.db, *sources, cache_path); !s) {
      out.save_error = s.error().message;
    }
  }
  return out;
}

}  // namespace posewatch
