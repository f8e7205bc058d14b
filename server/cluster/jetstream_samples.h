#pragma once
// The sessions' samples replicated in a NATS JetStream stream (docs/cluster.md):
// one subject per session, one message per stored batch, acknowledged by
// JetStream before the capture node is. The stream is made (or its settings
// brought up to date) on connecting.

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "server/cluster/nats_connection.h"
#include "server/session/sample_replica.h"

struct __jsCtx;

namespace posewatch {

struct JetStreamOptions {
  int replicas = 1;  // 3 on a 3-node cluster: a node may die and nothing is lost
  // A publish not acknowledged in this long failed: the node is refused
  // with a storage error, keeps its samples and sends them again.
  double publish_timeout_seconds = 5;
  // How long JetStream drops a message whose id it has seen.
  double duplicate_window_seconds = 120;
  double max_age_days = 7;  // the stream forgets older samples (the capture logs keep them)
};

class JetStreamSamples : public SampleReplicas {
 public:
  // Makes the stream on CONNECTION (which outlives this); an error names the
  // URLs and why. LASTING (when given) says whether the error will not pass
  // by waiting (a stream there with other settings, more copies than a
  // standalone server keeps), not NATS away or a cluster short of nodes.
  static Result<std::unique_ptr<JetStreamSamples>> Create(NatsConnection& connection,
                                                          const JetStreamOptions& options,
                                                          bool* lasting = nullptr);
  ~JetStreamSamples() override;
  JetStreamSamples(const JetStreamSamples&) = delete;
  JetStreamSamples& operator=(const JetStreamSamples&) = delete;

  Result<std::unique_ptr<SampleReplica>> Open(const std::string& session_id,
                                              std::function<void()> changed) override;

  // The subject of run RUN_ID of SESSION_ID: pw.samples.<id>.<run>, with
  // the id's dots (a subject's separator) as '~' (which no id has).
  static std::string Subject(const std::string& session_id, uint64_t run_id);
  // The headers each message carries.
  static constexpr const char* kRunHeader = "pw-run";
  static constexpr const char* kFromHeader = "pw-from";  // "SITE:SEQUENCE,..." before this batch
  static constexpr const char* kNumberHeader = "pw-number";  // "REPLICA:NUMBER", for its ack

  class Replica;

 private:
  struct Callbacks;  // the NATS library's, on its threads
  explicit JetStreamSamples(JetStreamOptions options) : options_(std::move(options)) {}

  JetStreamOptions options_;
  __jsCtx* js_ = nullptr;
  std::mutex mutex_;                       // the replicas' state, and this map
  std::map<uint64_t, Replica*> replicas_;  // the open ones, by id
  uint64_t last_replica_id_ = 0;
};

}  // namespace posewatch
