#pragma once
// A fixed set of threads (as many as the cores the server may use) that run
// every session's reconstruction, session after session in turns (a task
// does a bounded step per turn): a patient whose frames arrive in a burst
// takes turns with the others instead of holding a thread, and a core never
// juggles one thread per patient.

#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

namespace posewatch {

class ReconstructionPool {
 public:
  // What the pool runs: a bounded step of work per turn, never two at once.
  class Task {
   public:
    virtual ~Task() = default;
    // Does one step (the caller holds no lock); may find nothing to do.
    virtual void RunOne() = 0;
    // Whether another step waits (called with the pool's lock held).
    virtual bool HasWork() const = 0;

   private:
    friend class ReconstructionPool;
    bool scheduled_ = false;  // in the pool's turn or running (the pool's lock)
  };

  // THREADS 0: one per core this process may run on.
  explicit ReconstructionPool(int threads = 0);
  ~ReconstructionPool();
  ReconstructionPool(const ReconstructionPool&) = delete;
  ReconstructionPool& operator=(const ReconstructionPool&) = delete;

  // TASK has work: it gets its turn (once, however often this is called).
  void Schedule(Task* task);
  // Returns once TASK is neither waiting for its turn nor running; it must
  // have no work left (or it would be scheduled again).
  void Forget(Task* task);
  int threads() const { return static_cast<int>(threads_.size()); }

 private:
  void Run();

  std::mutex mutex_;
  std::condition_variable wake_, idle_;
  std::deque<Task*> turn_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

// The cores this process may run on (its affinity: taskset counts).
int UsableCores();

}  // namespace posewatch
