#pragma once
// The preprocessed database and its index in one versioned binary file, so a
// later start loads in a fraction of a second instead of rebuilding. A cache
// is trusted only when its format version, checksum, build parameters and
// the list of source files (path, size, modification time) all match; a
// stale, truncated or corrupt cache is reported and rebuilt.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "common/skeleton/skeleton_mapping.h"
#include "server/database/database_builder.h"
#include "server/database/motion_database.h"

namespace posewatch {

// 2: a twelfth site (waist) in the per-frame sensors. 3: the velocities of
// the remotes' points (site_velocities).
inline constexpr uint32_t kDatabaseCacheVersion = 3;

struct SourceFile {
  std::string path;
  uint64_t size = 0;
  int64_t mtime_ns = 0;
  bool operator==(const SourceFile&) const = default;
};

// The files a database is built from: takes, description tables, mappings.
struct SourceManifest {
  std::vector<SourceFile> files;
  static Result<SourceManifest> Scan(const std::vector<std::filesystem::path>& folders,
                                     const std::filesystem::path& mapping_dir);
};

Status SaveDatabaseCache(const MotionDatabase& db, const SourceManifest& sources,
                         const std::filesystem::path& path);

// The error says why the cache cannot be used (missing, other version,
// corrupt, stale).
Result<MotionDatabase> LoadDatabaseCache(const std::filesystem::path& path,
                                         const SourceManifest& sources,
                                         const DatabaseParams& params,
                                         const std::vector<SkeletonMapping>& mappings);

// $POSEWATCH_CACHE_DIR, else $XDG_CACHE_HOME/posewatch, else ~/.cache/posewatch;
// the file name is a hash of the folders and parameters.
std::filesystem::path DefaultCachePath(const std::vector<std::filesystem::path>& folders,
                                       const DatabaseParams& params);

struct OpenedDatabase {
  MotionDatabase db;
  bool from_cache = false;
  std::string rebuild_reason;  // why the cache was not used, when it was not
  std::string save_error;      // the cache could not be written (the database is still fine)
  double seconds = 0;          // to load or to build
  BuildTimings timings;        // when built
  std::filesystem::path cache_path;
};

// Loads the cache at CACHE_PATH when it is valid, else builds the database
// and writes the cache (an empty path means DefaultCachePath; "-" means no cache).
Result<OpenedDatabase> OpenDatabase(const std::vector<std::filesystem::path>& folders,
                                    const DatabaseParams& params,
                                    const std::filesystem::path& mapping_dir,
                                    std::filesystem::path cache_path = {});

}  // namespace posewatch
