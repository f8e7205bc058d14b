// The live path's per-frame work allocates nothing: every session
// reconstructs 30 frames a second, and a heap call per frame is a lock and a
// cache miss shared by all of them. This binary counts every operator new.

#include <atomic>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "common/motion/prepared_take.h"
#include "common/sensors/virtual_sensors.h"
#include "server/database/database_cache.h"
#include "server/reconstruction/reconstructor.h"
#include "tests/support/test_paths.h"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  return operator new(size);
}
void* operator new(std::size_t size, std::align_val_t align) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t a = static_cast<std::size_t>(align);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t align) {
  return operator new(size, align);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}

namespace posewatch {
namespace {

const MotionDatabase& Cmu() {
  static const MotionDatabase* db = [] {
    Result<OpenedDatabase> o =
        OpenDatabase({testing::MocapDir() / "cmu-cc"}, {}, testing::SkeletonDir(), "-");
    EXPECT_TRUE(o) << o.error().message;
    return new MotionDatabase(std::move(o->db));
  }();
  return *db;
}

// Allocations per database frame after the first second, over a take of
// noisy simulated remotes at 100 Hz.
double AllocationsPerFrame(Method method) {
  const MotionDatabase& db = Cmu();
  Result<std::vector<SkeletonMapping>> mappings = LoadMappings(testing::SkeletonDir());
  Result<PreparedTake> take =
      PrepareTake(testing::MocapDir() / "cmu-cc/001_01.bvh", *mappings, 100);
  EXPECT_TRUE(take) << take.error().message;
  SensorTrack sensors = ComputeVirtualSensors(take->global, 100, take->joints, *take->mapping);
  ApplyNoise(NoiseModel::kWiimote, 1, take->mapping->up, &sensors);
  ReconstructorOptions options;
  options.method = method;
  Result<std::unique_ptr<Reconstructor>> rec = Reconstructor::Create(db, options);
  EXPECT_TRUE(rec) << rec.error().message;
  SensorInput input;
  input.present.set();
  int poses = 0;
  long counted = 0;
  int counted_poses = 0;
  for (int f = 0; f < sensors.frame_count; ++f) {
    input.time = f / sensors.rate;
    input.readings = sensors.frames[f];
    const bool warm = f >= 100;
    const long before = g_allocations.load();
    int now = 0;
    (*rec)->PushSample(input, [&](const PoseFrame&) { ++now; });
    if (warm) {
      counted += g_allocations.load() - before;
      counted_poses += now;
    }
    poses += now;
  }
  EXPECT_GT(counted_poses, 500);
  return counted_poses ? static_cast<double>(counted) / counted_poses : -1;
}

// One is left, inside FLANN: its exact search (KDTreeSingleIndex::
// findNeighbors) makes a vector of the query's per-axis distances per query.
// The project's code and the energy's solver add none.
constexpr double kFlannPerFrame = 1;

TEST(Allocation, CiolngReconstructsAFrameWithoutTheHeap) {
  EXPECT_LE(AllocationsPerFrame(Method::kCiolng), kFlannPerFrame);
}

TEST(Allocation, OlngReconstructsAFrameWithoutTheHeap) {
  EXPECT_LE(AllocationsPerFrame(Method::kOlng), kFlannPerFrame);
}

}  // namespace
}  // namespace posewatch
