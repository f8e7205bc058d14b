// The live path's per-frame work allocates nothing: every session
// reconstructs 30 frames a second, and a heap call per frame is a lock and a
// cache miss shared by all of them. This binary counts every heap allocation.

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <vector>

#include <Eigen/Core>

#include <gtest/gtest.h>

#include "common/motion/prepared_take.h"
#include "common/sensors/virtual_sensors.h"
#include "server/database/database_cache.h"
#include "server/reconstruction/reconstructor.h"
#include "tests/support/cmu_database.h"
#include "tests/support/test_paths.h"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

// Every heap allocation goes through these (operator new, Eigen, FLANN and
// the C library alike); glibc's own are underneath. AddressSanitizer has its
// own allocator in their place, so under it the tests are skipped.
#if !defined(__SANITIZE_ADDRESS__)
extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);

void* malloc(size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
void* calloc(size_t n, size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, size);
}
void* aligned_alloc(size_t align, size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(align, size);
}
void* memalign(size_t align, size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(align, size);
}
int posix_memalign(void** out, size_t align, size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  *out = __libc_memalign(align, size);
  return *out != nullptr ? 0 : ENOMEM;
}
}
constexpr bool kCounting = true;
#else
constexpr bool kCounting = false;
#endif

namespace posewatch {
namespace {

// The most allocations of one sample (completing a database frame or not)
// after the first second, over a take of noisy simulated remotes at 100 Hz.
long MostAllocationsPerSample(Method method) {
  const MotionDatabase& db = testing::CmuDatabase();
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
  long most = 0;
  int counted_poses = 0;
  for (int f = 0; f < sensors.frame_count; ++f) {
    input.time = f / sensors.rate;
    input.readings = sensors.frames[f];
    const bool warm = f >= 100;
    const long before = g_allocations.load();
    int now = 0;
    (*rec)->PushSample(input, [&](const PoseFrame&) { ++now; });
    if (warm) {
      most = std::max(most, g_allocations.load() - before);
      counted_poses += now;
    }
  }
  EXPECT_GT(counted_poses, 500);
  return most;
}

// The counter sees operator new, Eigen and malloc, so the tests below can fail.
TEST(Allocation, TheCounterSeesEveryAllocator) {
  if (!kCounting) GTEST_SKIP() << "AddressSanitizer owns malloc here";
  long before = g_allocations.load();
  auto* v = new std::vector<int>(4);
  EXPECT_EQ(g_allocations.load() - before, 2);
  delete v;
  before = g_allocations.load();
  Eigen::VectorXd e(100);
  EXPECT_EQ(g_allocations.load() - before, 1);
  before = g_allocations.load();
  void* p = std::malloc(16);
  EXPECT_EQ(g_allocations.load() - before, 1);
  std::free(p);
}

// One is left, inside FLANN: its exact search (KDTreeSingleIndex::
// findNeighbors) makes a vector of the query's per-axis distances per query.
// The project's code and the energy's solver add none.
constexpr long kFlannPerFrame = 1;

TEST(Allocation, CiolngReconstructsAFrameWithoutTheHeap) {
  if (!kCounting) GTEST_SKIP() << "AddressSanitizer owns malloc here";
  EXPECT_LE(MostAllocationsPerSample(Method::kCiolng), kFlannPerFrame);
}

TEST(Allocation, OlngReconstructsAFrameWithoutTheHeap) {
  if (!kCounting) GTEST_SKIP() << "AddressSanitizer owns malloc here";
  EXPECT_LE(MostAllocationsPerSample(Method::kOlng), kFlannPerFrame);
}

}  // namespace
}  // namespace posewatch
