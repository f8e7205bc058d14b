#pragma once
// A second durable store of a session's samples on another machine (the
// cluster's replicated stream, docs/cluster.md): the capture node is told a
// sample is safe only once the capture log has it synced and the replica
// holds it too. No NATS here: server/cluster/ implements it.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/sensors/sensor_input.h"
#include "common/util/result.h"
#include "proto/posewatch.pb.h"

namespace posewatch {

// The newest sequence per site (0: none).
using SitePositions = std::array<uint64_t, kSensorSiteCount>;

// What a replica holds of one run: up to the first batch that does not
// follow on from those before it (a batch lost while later ones were
// taken), what the batches taken hold.
struct ReplicatedRun {
  size_t batches = 0;  // taken
  SitePositions held{};
  size_t after_gap = 0;  // batches left out: they follow a batch the replica lacks
  size_t unusable = 0;   // messages that are no batch of this run (left out)
};

class SampleReplica {
 public:
  virtual ~SampleReplica() = default;
  // Sends FRESH (one batch's new samples of run RUN_ID; before it the run
  // held FROM); the replica numbers what it is given 1, 2, 3, ... and
  // returns the number.
  virtual uint64_t Publish(uint64_t run_id, const wire::SampleBatch& fresh,
                           const SitePositions& from) = 0;
  // The highest N such that every batch up to N is held by the replica, or
  // why one of them is not (it stays an error until Forget).
  virtual Result<uint64_t> Held() = 0;
  // What was published and is not held yet will be sent again under new
  // numbers: its outcome no longer counts, and Held() is the newest number.
  virtual void Forget() = 0;
  // What the replica holds of run RUN_ID: another server's take, to carry
  // on where that server left it, or what a restarted one did not replicate.
  // Each batch taken goes to TAKE as it is read, in the order it is taken
  // (an hour of samples is never held whole; a batch after a gap waits,
  // and is taken once the gap is filled); TAKE returning false stops the
  // read, an error. Called on a thread of the session's own, while the io
  // thread may call the others (the reading takes seconds for a long run).
  virtual Result<ReplicatedRun> Run(uint64_t run_id,
                                    const std::function<bool(wire::SampleBatch&)>& take) = 0;
};

class SampleReplicas {
 public:
  virtual ~SampleReplicas() = default;
  // The replica of session SESSION_ID's samples. CHANGED is called, on any
  // thread, whenever Held() may have changed; not after the replica is gone.
  virtual Result<std::unique_ptr<SampleReplica>> Open(const std::string& session_id,
                                                      std::function<void()> changed) = 0;
};

}  // namespace posewatch
