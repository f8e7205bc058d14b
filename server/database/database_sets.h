#pragma once
// The database of each set of remotes patients wear. The server opens its
// default set at start; a node wearing another set (a remote fewer, or only
// the belt) gets the database of exactly its remotes, so it is reconstructed
// from what it wears, never from imputed values. Such a database is loaded
// from its cache or built on first use, on a thread of its own, then kept
// for every session that wears the same set.

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <vector>

#include "server/database/motion_database.h"

namespace posewatch {

struct DatabaseSource {
  std::vector<std::filesystem::path> folders;
  DatabaseParams params;  // sensors: the default set's
  std::filesystem::path mapping_dir;
  // "-": no cache; empty: DefaultCachePath per set; else the default set's
  // cache, the others' beside it.
  std::filesystem::path cache;
};

class DatabaseSets {
 public:
  using Logger = std::function<void(const std::string&)>;
  // Only DEFAULT_DB: other sets cannot be built (their sessions run without
  // a reconstruction).
  explicit DatabaseSets(const MotionDatabase& default_db) : default_(default_db) {}
  // At most MAX_SETS other sets are held (each is a whole database in
  // memory); a new one is started BUILD_SPACING_SECONDS after the last at
  // the soonest (each takes a core for about a second).
  DatabaseSets(const MotionDatabase& default_db, DatabaseSource source, Logger log,
               size_t max_sets = 4, double build_spacing_seconds = 10);
  ~DatabaseSets();
  DatabaseSets(const DatabaseSets&) = delete;
  DatabaseSets& operator=(const DatabaseSets&) = delete;

  const MotionDatabase& default_db() const { return default_; }
  // The database of SET, held for as long as the caller keeps it; null
  // while it is being made or waits its turn, or when it cannot be: NEVER is
  // then set, for good when it could not be made (logged once), for now
  // when every place is held by sets in use. A set no one uses gives its
  // place to another. Asking starts making it. Thread-safe.
  std::shared_ptr<const MotionDatabase> Get(const SensorSet& set, bool* never = nullptr);

 private:
  // An unused set's place for another (the one asked for longest ago); false: none is free.
  bool FreePlace();

  struct Held {
    std::shared_ptr<const MotionDatabase> db;  // null while being made
    double asked_s = 0;                        // last asked for (SteadySeconds)
  };
  const MotionDatabase& default_;
  std::optional<DatabaseSource> source_;
  Logger log_;
  std::mutex mutex_;
  std::map<std::string, Held> sets_;  // by set name
  std::set<std::string> refused_;     // could not be made: never asked again
  std::set<std::string> full_told_;   // logged as waiting for a place
  std::set<std::string> cached_;      // given a cache file (at most kCachedSets)
  size_t max_sets_ = 0;
  double build_spacing_seconds_ = 0, built_s_ = -1e9;
  std::thread builder_;  // the set being made, or the last one made
  bool building_ = false;
  bool stopping_ = false;  // no new set is started (one being made is waited for)
};

}  // namespace posewatch
