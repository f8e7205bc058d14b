#include "server/database/database_sets.h"

#include "server/database/database_cache.h"

namespace posewatch {

DatabaseSets::DatabaseSets(const MotionDatabase& default_db, DatabaseSource source, Logger log,
                           size_t max_sets)
    : default_(default_db), source_(std::move(source)), log_(std::move(log)), max_sets_(max_sets) {}

DatabaseSets::~DatabaseSets() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  for (std::thread& t : builders_) t.join();
}

const MotionDatabase* DatabaseSets::Get(const SensorSet& set, bool* never) {
  if (never) *never = false;
  if (set.name == default_.layout.sensors.name) return &default_;
  std::lock_guard lock(mutex_);
  if (auto it = sets_.find(set.name); it != sets_.end()) return it->second.get();
  if (refused_.count(set.name)) {
    if (never) *never = true;
    return nullptr;
  }
  // A capture node chooses its set, and each set holds a whole database in
  // memory: one is made at a time, and only so many.
  if (stopping_ || building_) return nullptr;
  if (!source_ || sets_.size() >= max_sets_) {
    if (never) *never = true;
    if (refused_.insert(set.name).second && log_) {
      log_("sensor set " + set.name + ": no database for it (" +
           (source_ ? std::to_string(max_sets_) + " other sets are held already"
                    : std::string("only the default set")) +
           "); the trunk's posture only");
    }
    return nullptr;
  }
  sets_.try_emplace(set.name);
  building_ = true;
  DatabaseParams params = source_->params;
  params.sensors = set.name;
  std::filesystem::path cache = source_->cache;
  if (!cache.empty() && cache != "-") {
    cache =
        cache.parent_path() / (cache.stem().string() + "." + set.name + cache.extension().string());
  }
  builders_.emplace_back([this, name = set.name, params, cache] {
    Result<OpenedDatabase> opened =
        OpenDatabase(source_->folders, params, source_->mapping_dir, cache);
    std::lock_guard lock(mutex_);
    building_ = false;
    if (!opened) {
      // Not tried again, and it holds no place among the sets made.
      sets_.erase(name);
      refused_.insert(name);
      log_("sensor set " + name + ": no database: " + opened.error().message);
      return;
    }
    log_("sensor set " + name + ": database " + (opened->from_cache ? "loaded" : "built") + " in " +
         std::to_string(opened->seconds).substr(0, 5) + " s");
    sets_[name] = std::make_unique<MotionDatabase>(std::move(opened->db));
  });
  return nullptr;
}

}  // namespace posewatch
