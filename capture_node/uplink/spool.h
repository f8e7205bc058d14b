#pragma once
// The capture node's on-disk spool: every sample is numbered and written
// here before it is sent, and stays until the server acknowledges it, so a
// network or server outage, or a restart of the node, loses nothing. The
// folder holds `pending.pwlog` (a sample log) and `state` (run id, next and
// acknowledged sequence per site).

#include <deque>
#include <filesystem>
#include <memory>

#include "proto/posewatch.pb.h"
#include "proto/sample_log.h"

namespace posewatch {

class Spool {
 public:
  static Result<std::unique_ptr<Spool>> Open(const std::filesystem::path& dir);

  uint64_t run_id() const { return run_id_; }
  // Numbers SAMPLES (per site, continuing the run) and stores them.
  Status Add(std::vector<wire::SensorSample>* samples);
  // Forgets what the server has. Returns how many samples were dropped.
  Result<size_t> Acknowledge(const google::protobuf::RepeatedPtrField<wire::StreamPosition>& got);
  // An error when the server says it holds a sample this node never made:
  // another device sends under this node's credential and run.
  Status CheckHeld(const google::protobuf::RepeatedPtrField<wire::StreamPosition>& got) const;
  // A welcome's HELD. Where the server holds numbers this process did not
  // send (on the first welcome since the spool was opened: from the resume
  // point on, a tail the log lost to a power cut; later: beyond what this
  // node made, another device under its credential and run), those numbers
  // are taken: this node's samples numbered there are numbered after them,
  // so none is taken for what is stored. Returns what it did, for the log
  // (empty: nothing to do); on an error nothing changed.
  Result<std::string> Rebase(const google::protobuf::RepeatedPtrField<wire::StreamPosition>& held);
  const std::deque<wire::SensorSample>& pending() const { return pending_; }
  // Writes the state file now (it is otherwise written at most twice a second).
  Status SaveState();

 private:
  explicit Spool(std::filesystem::path dir) : dir_(std::move(dir)) {}
  Status Load();

  std::filesystem::path dir_;
  uint64_t run_id_ = 0;
  std::array<uint64_t, 16> next_{}, acked_{};
  std::array<uint64_t, 16> resumed_{};  // next_ when the spool was opened
  bool rebased_once_ = false;           // the first welcome has been seen
  std::deque<wire::SensorSample> pending_;
  SampleLogWriter log_;
  size_t logged_since_compaction_ = 0;
  int64_t state_saved_us_ = 0;
};

}  // namespace posewatch
