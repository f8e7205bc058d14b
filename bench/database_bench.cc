// Motion database benchmarks: build from BVH, load from the cache, kNN query
// time and recall, and how query time and memory grow with the database.
//
//   posewatch-bench-db                      # bandai, the targets
//   POSEWATCH_BENCH_COLLECTION=cmu-cc posewatch-bench-db
//
// Recall is the fraction of the exact K nearest neighbours (brute force)
// that the index returns, for queries made as live ones are: virtual
// sensors of database takes through the `wiimote` noise model.

#include <sys/resource.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <random>

#include <benchmark/benchmark.h>

#include "common/motion/prepared_take.h"
#include "common/sensors/virtual_sensors.h"
#include "server/database/database_cache.h"

namespace pw = posewatch;

namespace {

constexpr int kK = 16;

std::filesystem::path Collection() {
  const char* name = std::getenv("POSEWATCH_BENCH_COLLECTION");
  return std::filesystem::path(POSEWATCH_MOCAP_DIR) / (name != nullptr ? name : "bandai");
}

double PeakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

// The collection with the default parameters except SEARCH_DIMS.
const pw::MotionDatabase& Database(int search_dims = pw::DatabaseParams{}.search_dims) {
  static std::map<int, pw::MotionDatabase> dbs;
  auto it = dbs.find(search_dims);
  if (it != dbs.end()) return it->second;
  pw::DatabaseParams p;
  p.search_dims = search_dims;
  auto o = pw::OpenDatabase({Collection()}, p, POSEWATCH_SKELETON_DIR, "-");
  if (!o) {
    std::fprintf(stderr, "%s\n", o.error().message.c_str());
    std::exit(1);
  }
  return dbs[search_dims] = std::move(o->db);
}

// Live-like raw features: every 10th take resimulated with wiimote noise.
const std::vector<float>& RawQueries() {
  static const std::vector<float> queries = [] {
    const pw::MotionDatabase& db = Database(0);
    auto mappings = pw::LoadMappings(POSEWATCH_SKELETON_DIR);
    std::vector<float> out;
    std::vector<float> feature(db.layout.Dimension());
    for (size_t t = 0; t < db.takes.size(); t += 10) {
      auto prepared = pw::PrepareTake(db.takes[t].file, *mappings, db.params.rate);
      if (!prepared) continue;
      pw::SensorTrack sensors = pw::ComputeVirtualSensors(prepared->global, db.params.rate,
                                                          prepared->joints, *prepared->mapping);
      pw::ApplyNoise(pw::NoiseModel::kWiimote, t, prepared->mapping->up, &sensors);
      for (int f = db.layout.window - 1; f < sensors.frame_count; f += 5) {
        pw::ComputeTrackFeature(db.layout, sensors, f, feature);
        out.insert(out.end(), feature.begin(), feature.end());
      }
    }
    return out;
  }();
  return queries;
}

std::vector<float> Project(const pw::PcaProjection& p, const std::vector<float>& raw) {
  const size_t rows = raw.size() / p.input_dim;
  std::vector<float> out(rows * p.output_dim);
  for (size_t r = 0; r < rows; ++r) {
    p.Apply(std::span(raw.data() + r * p.input_dim, p.input_dim),
            std::span(out.data() + r * p.output_dim, p.output_dim));
  }
  return out;
}

// Times queries against INDEX and reports recall against brute force.
void RunQueries(benchmark::State& state, const pw::FeatureIndex& index, const float* data,
                size_t rows, size_t dim, const std::vector<float>& q, size_t recall_queries) {
  const size_t nq = q.size() / dim;
  std::vector<int> idx(kK);
  std::vector<float> dist(kK);
  size_t i = 0;
  for (auto _ : state) {
    index.Search(std::span(q.data() + (i++ % nq) * dim, dim), idx, dist);
    benchmark::DoNotOptimize(idx.data());
  }
  int found = 0, total = 0;
  const size_t step = std::max<size_t>(1, nq / recall_queries);
  for (size_t k = 0; k < nq; k += step) {
    index.Search(std::span(q.data() + k * dim, dim), idx, dist);
    const std::vector<int> exact =
        pw::ExactNeighbours(data, rows, dim, std::span(q.data() + k * dim, dim), kK);
    for (int x : idx) found += std::find(exact.begin(), exact.end(), x) != exact.end();
    total += kK;
  }
  state.counters["recall"] = static_cast<double>(found) / total;
  state.counters["rows"] = static_cast<double>(rows);
  state.counters["dim"] = static_cast<double>(dim);
}

void BM_Build(benchmark::State& state) {
  for (auto _ : state) {
    auto o = pw::OpenDatabase({Collection()}, {}, POSEWATCH_SKELETON_DIR, "-");
    if (!o) state.SkipWithError(o.error().message.c_str());
    state.counters["frames"] = o->db.frame_count;
    state.counters["load_s"] = o->timings.load_s;
    state.counters["preprocess_s"] = o->timings.preprocess_s;
    state.counters["index_s"] = o->timings.index_s;
  }
  state.counters["peak_rss_mb"] = PeakRssMb();
}
BENCHMARK(BM_Build)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_LoadCache(benchmark::State& state) {
  const auto path = std::filesystem::temp_directory_path() / "posewatch-bench-cache.pwdb";
  auto built = pw::OpenDatabase({Collection()}, {}, POSEWATCH_SKELETON_DIR, path);
  if (!built) state.SkipWithError(built.error().message.c_str());
  for (auto _ : state) {
    auto o = pw::OpenDatabase({Collection()}, {}, POSEWATCH_SKELETON_DIR, path);
    if (!o || !o->from_cache) state.SkipWithError("cache not used");
    benchmark::DoNotOptimize(o->db.frame_count);
  }
  state.counters["cache_mb"] = std::filesystem::file_size(path) / 1e6;
  std::filesystem::remove(path);
}
BENCHMARK(BM_LoadCache)->Unit(benchmark::kMillisecond)->Iterations(5);

// Args: trees (0 = exact single kd-tree), checks, principal components searched.
void BM_Knn(benchmark::State& state) {
  const pw::MotionDatabase& db = Database(static_cast<int>(state.range(2)));
  pw::IndexParams p;
  p.exact = state.range(0) == 0;
  p.trees = static_cast<int>(std::max<int64_t>(1, state.range(0)));
  p.checks = static_cast<int>(state.range(1));
  pw::FeatureIndex index;
  const size_t dim = db.search_dim();
  if (!index.Build(db.features.data(), db.indexed_frames.size(), dim, p)) {
    state.SkipWithError("build failed");
  }
  RunQueries(state, index, db.features.data(), db.indexed_frames.size(), dim,
             Project(db.projection, RawQueries()), 300);
  state.counters["variance_kept"] = db.projection.kept_variance;
}
BENCHMARK(BM_Knn)
    ->Unit(benchmark::kMicrosecond)
    ->ArgsProduct({{1, 4, 8}, {32, 64, 128, 256, 512}, {16, 24, 32}})
    ->ArgsProduct({{4}, {128, 512}, {0}})
    ->Args({0, 0, 24});

// The database grown to N rows: the collection, its left/right mirror, then
// repeated copies with thesis-level jitter so that no two rows coincide.
const std::vector<float>& Grown(size_t rows) {
  static std::map<size_t, std::vector<float>> cache;
  auto it = cache.find(rows);
  if (it != cache.end()) return it->second;
  const pw::MotionDatabase& db = Database(0);
  const size_t dim = db.layout.Dimension();
  const size_t base = db.indexed_frames.size();
  // Mirroring swaps left and right sites and negates the lateral (x) axis.
  std::vector<int> site_of(db.layout.sensors.sites.size());
  for (size_t s = 0; s < site_of.size(); ++s) {
    pw::SensorSite m = db.layout.sensors.sites[s];
    const int id = static_cast<int>(m);
    if (id <= 3) m = static_cast<pw::SensorSite>(id ^ 1);  // wrists and ankles come in pairs
    site_of[s] = static_cast<int>(
        std::find(db.layout.sensors.sites.begin(), db.layout.sensors.sites.end(), m) -
        db.layout.sensors.sites.begin());
  }
  std::vector<float> out;
  out.reserve(rows * dim);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> jitter(-0.01f, 0.01f);
  const size_t per_frame = db.layout.sensors.sites.size() * 3;
  for (size_t r = 0; out.size() < rows * dim; ++r) {
    const size_t copy = r / base;
    const float* src = db.features.data() + (r % base) * dim;
    for (size_t c = 0; c < dim; ++c) {
      float v = src[c];
      if (copy % 2 == 1) {  // mirrored copy
        const size_t frame = c / per_frame, site = (c % per_frame) / 3, axis = c % 3;
        v = src[frame * per_frame + site_of[site] * 3 + axis] * (axis == 0 ? -1.0f : 1.0f);
      }
      if (copy >= 2) v += jitter(rng);
      out.push_back(v);
    }
  }
  return cache[rows] = std::move(out);
}

void BM_KnnScaling(benchmark::State& state) {
  const size_t dim = Database(0).layout.Dimension();
  const size_t rows = static_cast<size_t>(state.range(0));
  const std::vector<float>& raw = Grown(rows);
  // As the builder does: principal components of the grown data, then the trees.
  const pw::PcaProjection projection =
      pw::PcaProjection::Fit(raw.data(), rows, dim, pw::DatabaseParams{}.search_dims);
  const std::vector<float> data = Project(projection, raw);
  pw::FeatureIndex index;
  if (!index.Build(data.data(), rows, projection.output_dim, pw::IndexParams{})) {
    state.SkipWithError("build failed");
  }
  RunQueries(state, index, data.data(), rows, projection.output_dim,
             Project(projection, RawQueries()), 100);
  state.counters["features_mb"] = data.size() * sizeof(float) / 1e6;
  state.counters["index_mb"] = index.MemoryBytes() / 1e6;
}
BENCHMARK(BM_KnnScaling)
    ->Unit(benchmark::kMicrosecond)
    ->Arg(10000)
    ->Arg(30000)
    ->Arg(100000)
    ->Arg(300000)
    ->Arg(1000000);

}  // namespace

BENCHMARK_MAIN();
