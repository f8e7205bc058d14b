#include "server/database/database_sets.h"

#include "server/database/database_cache.h"

namespace posewatch {

DatabaseSets::DatabaseSets(const MotionDatabase& default_db, DatabaseSource source, Logger log)
    : default_(default_db), source_(std::move(source)), log_(std::move(log)) {}

DatabaseSets::~DatabaseSets() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  for (std::thread& t : builders_) t.join();
}

const MotionDatabase* DatabaseSets::Get(const SensorSet& set) {
  if (set.name == default_.layout.sensors.name) return &default_;
  std::lock_guard lock(mutex_);
  auto [it, fresh] = sets_.try_emplace(set.name);
  if (!fresh || stopping_) return it->second.get();
  if (!source_) {
    if (log_) log_("sensor set " + set.name + ": no database for it (only the default set)");
    return nullptr;
  }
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
    if (!opened) {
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
