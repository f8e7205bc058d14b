#include "server/session/reconstruction_pool.h"

#include <sched.h>

#include <algorithm>

namespace posewatch {

int UsableCores() {
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof(set), &set) != 0) {
    return std::max(1u, std::thread::hardware_concurrency());
  }
  return std::max(1, CPU_COUNT(&set));
}

ReconstructionPool::ReconstructionPool(int threads) {
  const int n = threads > 0 ? threads : UsableCores();
  for (int i = 0; i < n; ++i) threads_.emplace_back([this] { Run(); });
}

ReconstructionPool::~ReconstructionPool() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void ReconstructionPool::Schedule(Task* task) {
  {
    std::lock_guard lock(mutex_);
    if (task->scheduled_) return;
    task->scheduled_ = true;
    turn_.push_back(task);
  }
  wake_.notify_one();
}

void ReconstructionPool::Forget(Task* task) {
  std::unique_lock lock(mutex_);
  idle_.wait(lock, [&] { return !task->scheduled_; });
}

void ReconstructionPool::Run() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return stopping_ || !turn_.empty(); });
    if (turn_.empty()) return;
    Task* task = turn_.front();
    turn_.pop_front();
    lock.unlock();
    task->RunOne();
    lock.lock();
    // Back of the line if it has more; checked under the lock, so work
    // enqueued meanwhile either is seen here or schedules the task anew.
    if (task->HasWork()) {
      turn_.push_back(task);
    } else {
      task->scheduled_ = false;
      idle_.notify_all();
    }
  }
}

}  // namespace posewatch
