#pragma once
// What a session is told (SessionOptions) and what it counts
// (SessionCounters): shared by the session and its parts.

#include <filesystem>
#include <string>

#include "common/util/latency_histogram.h"
#include "server/history/history_store.h"
#include "server/reconstruction/reconstructor.h"
#include "server/session/reconstruction_pool.h"
#include "server/session/sample_intake.h"
#include "server/session/sample_replica.h"
#include "server/session/session_relay.h"
#include "server/session/stream_merger.h"
#include "server/surveillance/surveillance_monitor.h"

namespace posewatch {

struct SessionOptions {
  ReconstructorOptions reconstructor;
  MergerOptions merger;
  AlertRuleOptions alert_rules;
  double min_segment_seconds = 2.0;  // activity debouncing
  double lag_alert_seconds = 1.0;    // the reconstruction this far behind: an alert
  HistoryStore* history = nullptr;   // optional; outlives the session
  double offline_alert_seconds = 5;  // no capture node for this long: an alert
  std::filesystem::path data_dir;
  IntakeLimits intake;
  // Samples are acknowledged once fsynced: the capture log is synced this
  // long after the first unsynced batch, and every batch since is acknowledged.
  // Each fsync costs the server's core (docs/benchmarks.md); the node keeps
  // what is not acknowledged, so a longer interval loses nothing.
  double sync_interval_seconds = 0.5;
  // Frames waiting for the reconstruction; beyond this the capture node's
  // link stops being read until half of them are done (the node is sent
  // heartbeats meanwhile, so it does not take the pause for a dead server).
  size_t max_queued_frames = 4096;
  // The threads that reconstruct (shared by the server's sessions; none: the
  // session runs a pool of one of its own). Outlives the session.
  ReconstructionPool* pool = nullptr;
  // Where samples are replicated before they are acknowledged (the
  // cluster's stream; none: the capture log alone). Outlives the session.
  SampleReplicas* replicas = nullptr;
  // How long the io thread waits for a run new here to be read back (its
  // capture logs and the replica's copy) before the node is refused busy
  // and comes back: reading an hour of one patient takes seconds, which
  // every other session would wait too.
  double read_back_wait_seconds = 0.1;
  // How long a run whose takeover from the replica could not be written here
  // (a full disk) waits before it is read and written again: each try reads
  // the whole run, in one of the few reading places every session shares.
  double takeover_retry_seconds = 10;
  // Where what this session shows its viewers goes for the cluster's other
  // servers' viewers, and whence theirs comes (none: one server). Outlives the session.
  SessionRelay* relay = nullptr;
  // HOST[:PORT] of an avatar tool that gets this session's poses over VMC too.
  std::string vmc;
};

// Where a session's time goes: seconds of work by stage since it began
// (steady clock, on the thread doing it, so a thread that is preempted
// counts the wait too). The io thread decodes, admits, stores, syncs,
// merges, broadcasts poses and sends status; a pool thread reconstructs
// (with making, recording and posting each pose, and the history's
// segment rows) and runs the surveillance.
struct StageSeconds {
  double decode = 0, intake = 0, store = 0, sync = 0, merge = 0;
  double reconstruction = 0, surveillance = 0;
  double broadcast = 0, status = 0;
  // Calls F(name, seconds) for every stage, in the order of the data.
  template <class F>
  void ForEach(F&& f) const {
    for (const auto& [name, seconds] : {std::pair{"decode", decode},
                                        {"intake", intake},
                                        {"store", store},
                                        {"sync", sync},
                                        {"merge", merge},
                                        {"reconstruction", reconstruction},
                                        {"surveillance", surveillance},
                                        {"broadcast", broadcast},
                                        {"status", status}}) {
      f(name, seconds);
    }
  }
};

struct SessionCounters {
  uint64_t samples = 0, duplicates = 0, refused = 0, frames = 0, poses = 0, dropped_poses = 0;
  uint64_t batches = 0;
  size_t peak_queue = 0;   // frames that waited for the reconstruction at once
  double worst_lag_s = 0;  // how far the reconstruction fell behind the stream
  StageSeconds stages;
  // From the arrival of the batch that completed a pose's frame to the pose
  // going out to viewers: the server's own part of the latency.
  LatencyHistogram pose_latency;
};

}  // namespace posewatch
