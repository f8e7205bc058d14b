#pragma once
// A sample replica the test answers for: it holds what the test says, and
// its Run() may be held up until the test lets it go (a long run read back).

#include <algorithm>
#include <atomic>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include "server/session/sample_replica.h"

namespace posewatch::testing {

struct FakeReplicas : SampleReplicas {
  struct State {
    std::vector<wire::SampleBatch> published;
    uint64_t held = 0;
    std::optional<Error> failed;
    std::atomic<bool> unreadable{false};                           // Run() fails
    std::map<uint64_t, std::vector<wire::SampleBatch>> runs_held;  // what Run() reads of each run
    std::shared_future<void> gate;     // when set, Run() waits for it (on the reading thread)
    std::shared_future<void> between;  // when set, Run() waits for it after its first batch
    std::atomic<int> runs{0};          // Run() calls
    std::atomic<int> handed_before_stop{-1};  // batches a Run() handed before TAKE stopped it
    std::atomic<int> fail_after{-1};          // Run() fails once it has handed this many batches
    std::function<void()> changed;
  };
  std::shared_ptr<State> state = std::make_shared<State>();

  struct Replica : SampleReplica {
    std::shared_ptr<State> state;
    uint64_t Publish(uint64_t, const wire::SampleBatch& fresh, const SitePositions&) override {
      state->published.push_back(fresh);
      return state->published.size();
    }
    Result<uint64_t> Held() override {
      if (state->failed) return *state->failed;
      return state->held;
    }
    void Forget() override {
      state->failed.reset();
      state->held = state->published.size();
    }
    Result<ReplicatedRun> Run(uint64_t run_id,
                              const std::function<bool(wire::SampleBatch&)>& take) override {
      ++state->runs;
      if (state->gate.valid()) state->gate.wait();
      if (state->unreadable) return Error{"the stream cannot be read"};
      ReplicatedRun run;
      auto held = state->runs_held.find(run_id);
      if (held == state->runs_held.end()) return run;
      for (wire::SampleBatch b : held->second) {
        if (run.batches == 1 && state->between.valid()) state->between.wait();
        for (const wire::SensorSample& s : b.samples())
          run.held[s.site()] = std::max(run.held[s.site()], s.sequence());
        if (static_cast<int>(run.batches) == state->fail_after) {
          return Error{"the stream went away mid-read"};
        }
        ++run.batches;
        if (!take(b)) {
          state->handed_before_stop = static_cast<int>(run.batches);
          return Error{"stopped by its reader"};
        }
      }
      return run;
    }
  };
  Result<std::unique_ptr<SampleReplica>> Open(const std::string&,
                                              std::function<void()> changed) override {
    state->changed = std::move(changed);
    auto r = std::make_unique<Replica>();
    r->state = state;
    return std::unique_ptr<SampleReplica>(std::move(r));
  }
  // The replica holds its first N batches, and says so.
  void Hold(uint64_t n) {
    state->held = n;
    state->changed();
  }
};

}  // namespace posewatch::testing
