#include "server/session/reconstruction_pool.h"

#include <algorithm>
#include <atomic>
#include <memory>
#include <mutex>
#include <vector>

#include <gtest/gtest.h>

namespace posewatch {
namespace {

// A task of STEPS steps; records the order steps ran in, and whether two
// of its steps ever ran at once.
class Steps : public ReconstructionPool::Task {
 public:
  Steps(int id, int steps, std::vector<int>* order, std::mutex* m)
      : id_(id), left_(steps), order_(order), m_(m) {}
  void RunOne() override {
    if (running_.exchange(true)) overlapped_ = true;
    {
      std::lock_guard lock(*m_);
      if (left_ > 0) {  // a task scheduled again after its last step may find nothing
        order_->push_back(id_);
        --left_;
      }
    }
    running_ = false;
  }
  bool HasWork() const override {
    std::lock_guard lock(*m_);
    return left_ > 0;
  }
  void Add(int steps) {
    std::lock_guard lock(*m_);
    left_ += steps;
  }
  bool overlapped() const { return overlapped_; }

 private:
  int id_, left_;
  std::vector<int>* order_;
  std::mutex* m_;
  std::atomic<bool> running_{false}, overlapped_{false};
};

TEST(ReconstructionPool, EveryStepRunsOnceAndATaskNeverRunsTwiceAtOnce) {
  std::vector<int> order;
  std::mutex m;
  std::vector<std::unique_ptr<Steps>> tasks;
  for (int i = 0; i < 8; ++i) tasks.push_back(std::make_unique<Steps>(i, 200, &order, &m));
  {
    ReconstructionPool pool(4);
    EXPECT_EQ(pool.threads(), 4);
    for (auto& t : tasks) pool.Schedule(t.get());
    for (auto& t : tasks) pool.Schedule(t.get());  // a second call: still one turn at a time
    for (auto& t : tasks) pool.Forget(t.get());
  }
  EXPECT_EQ(order.size(), 8u * 200u);
  for (auto& t : tasks) EXPECT_FALSE(t->overlapped());
}

TEST(ReconstructionPool, ABurstTakesTurnsWithTheOthers) {
  std::vector<int> order;
  std::mutex m;
  Steps burst(0, 0, &order, &m), other(1, 0, &order, &m);
  burst.Add(100);
  other.Add(1);
  ReconstructionPool pool(1);
  {
    // Both are in line before the pool's first step can end (a step takes M),
    // however late this thread is scheduled.
    std::lock_guard lock(m);
    pool.Schedule(&burst);
    pool.Schedule(&other);
  }
  pool.Forget(&burst);
  pool.Forget(&other);
  ASSERT_EQ(order.size(), 101u);
  // The other task's step came within the first turns, not after the burst.
  const auto at = std::find(order.begin(), order.end(), 1) - order.begin();
  EXPECT_LT(at, 3);
}

TEST(ReconstructionPool, WorkAddedAfterTheLastStepIsRun) {
  std::vector<int> order;
  std::mutex m;
  Steps task(0, 1, &order, &m);
  ReconstructionPool pool(2);
  for (int round = 0; round < 200; ++round) {
    task.Add(1);
    pool.Schedule(&task);
  }
  pool.Forget(&task);
  EXPECT_EQ(order.size(), 201u);
}

TEST(ReconstructionPool, ZeroThreadsMeansOnePerUsableCore) {
  ReconstructionPool pool;
  EXPECT_EQ(pool.threads(), UsableCores());
  EXPECT_GE(UsableCores(), 1);
}

}  // namespace
}  // namespace posewatch
