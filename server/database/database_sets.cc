#include "server/database/database_sets.h"

#include "common/util/steady_seconds.h"
#include "server/database/database_cache.h"

namespace posewatch {
namespace {

// A node chooses its set, so one could ask for every set there is: only so
// many get a cache file (about 40 MB each) in a run of the server.
constexpr size_t kCachedSets = 16;

}  // namespace

DatabaseSets::DatabaseSets(const MotionDatabase& default_db, DatabaseSource source, Logger log,
                           size_t max_sets, double build_spacing_seconds)
    : default_(default_db),
      source_(std::move(source)),
      log_(std::move(log)),
      max_sets_(max_sets),
      build_spacing_seconds_(build_spacing_seconds) {}

DatabaseSets::~DatabaseSets() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  if (builder_.joinable()) builder_.join();
}

bool DatabaseSets::FreePlace() {
  auto oldest = sets_.end();
  for (auto it = sets_.begin(); it != sets_.end(); ++it) {
    // Held by the map alone: no take reconstructs with it.
    if (it->second.db && it->second.db.use_count() == 1 &&
        (oldest == sets_.end() || it->second.asked_s < oldest->second.asked_s)) {
      oldest = it;
    }
  }
  if (oldest == sets_.end()) return false;
  if (log_) log_("sensor set " + oldest->first + ": database let go, for another set");
  sets_.erase(oldest);
  return true;
}

std::shared_ptr<const MotionDatabase> DatabaseSets::Get(const SensorSet& set, bool* never) {
  if (never) *never = false;
  if (set.name == default_.layout.sensors.name) {
    return std::shared_ptr<const MotionDatabase>(std::shared_ptr<void>(), &default_);
  }
  std::lock_guard lock(mutex_);
  const double now = SteadySeconds();
  if (auto it = sets_.find(set.name); it != sets_.end()) {
    it->second.asked_s = now;
    return it->second.db;
  }
  if (refused_.count(set.name) || !source_ || max_sets_ == 0) {
    if (never) *never = true;
    if (refused_.insert(set.name).second && log_ && !source_) {
      log_("sensor set " + set.name + ": no database for it (only the default set); the " +
           "trunk's posture only");
    }
    return nullptr;
  }
  // One at a time, spaced out: a node that asks for set after set takes
  // one core a second at most every so often, not the reconstruction's.
  if (stopping_ || building_ || now - built_s_ < build_spacing_seconds_) return nullptr;
  if (sets_.size() >= max_sets_ && !FreePlace()) {
    if (never) *never = true;  // for this take; a later one may find a place
    if (full_told_.insert(set.name).second && log_) {
      log_("sensor set " + set.name + ": no database for it now (" + std::to_string(max_sets_) +
           " other sets are in use); the trunk's posture only");
    }
    return nullptr;
  }
  full_told_.erase(set.name);
  sets_[set.name].asked_s = now;
  building_ = true;
  built_s_ = now;
  DatabaseParams params = source_->params;
  params.sensors = set.name;
  std::filesystem::path cache = source_->cache;
  if (!cached_.count(set.name) && cached_.size() >= kCachedSets) {
    cache = "-";
  } else if (cache != "-") {
    cached_.insert(set.name);
    if (!cache.empty()) {
      cache = cache.parent_path() /
              (cache.stem().string() + "." + set.name + cache.extension().string());
    }
  }
  // One is made at a time: the last one's thread has ended, or is ending.
  if (builder_.joinable()) builder_.join();
  builder_ = std::thread([this, name = set.name, params, cache] {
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
    sets_[name].db = std::make_shared<const MotionDatabase>(std::move(opened->db));
  });
  return nullptr;
}

}  // namespace posewatch
