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
  // At most MAX_SETS other sets are made (each is a whole database in memory).
  DatabaseSets(const MotionDatabase& default_db, DatabaseSource source, Logger log,
               size_t max_sets = 4);
  ~DatabaseSets();
  DatabaseSets(const DatabaseSets&) = delete;
  DatabaseSets& operator=(const DatabaseSets&) = delete;

  const MotionDatabase& default_db() const { return default_; }
  // The database of SET; null while it is being made, or when it cannot be
  // (then NEVER is set; the reason is logged once). Asking starts making it,
  // when no other set is being made. Thread-safe.
  const MotionDatabase* Get(const SensorSet& set, bool* never = nullptr);

 private:
  const MotionDatabase& default_;
  std::optional<DatabaseSource> source_;
  Logger log_;
  std::mutex mutex_;
  // By set name; null until made (for good, when it could not be). Never removed.
  std::map<std::string, std::unique_ptr<MotionDatabase>> sets_;
  std::set<std::string> refused_;  // beyond the limit, or could not be made: never asked again
  size_t max_sets_ = 0;
  std::vector<std::thread> builders_;
  bool building_ = false;
  bool stopping_ = false;  // no new set is started (one being made is waited for)
};

}  // namespace posewatch
