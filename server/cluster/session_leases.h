#pragma once
// Session ownership through leases in a NATS key-value bucket with a TTL
// (docs/cluster.md, "Ownership"): a server takes a session's key with
// kvStore_Create, which only succeeds when no live owner holds it, and
// renews it at the revision it last wrote, so a stale owner cannot renew
// over a new one. A session not asked for (Holds) for keep_seconds is let
// go: its key expires and another server may take it. The bucket's
// calls run on a thread of their own, never on the caller's.

#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/cluster/nats_connection.h"
#include "server/net/session_owners.h"

struct __jsCtx;
struct __kvStore;

namespace posewatch {

struct LeaseOptions {
  std::string owner;  // this server's name, as others see it
  // A dead owner's sessions are free after this. Short, since a lease that
  // lapses (NATS slow) takes no session away; three renewals at least.
  double lease_seconds = 3;
  double renew_seconds = 1;
  // A session asked for is kept this long after the last ask: longer than
  // a refused capture node takes to come back, trying each server in turn
  // with its back-off (up to 4 s each).
  double keep_seconds = 15;
  int replicas = 1;
};

class SessionLeases : public SessionOwners {
 public:
  // Makes (or binds) the bucket pw_owners on CONNECTION, which outlives this.
  // LASTING (when given) says whether the error will not pass by waiting
  // (options that cannot be, a bucket with other leases).
  static Result<std::unique_ptr<SessionLeases>> Create(NatsConnection& connection,
                                                       const LeaseOptions& options,
                                                       bool* lasting = nullptr);
  ~SessionLeases() override;
  SessionLeases(const SessionLeases&) = delete;
  SessionLeases& operator=(const SessionLeases&) = delete;

  bool Holds(const std::string& session) override;
  std::string Owner(const std::string& session) override;
  std::vector<std::string> Lost() override;

 private:
  explicit SessionLeases(LeaseOptions options) : options_(std::move(options)) {}
  void Run();  // the thread: takes, renews and lets go
  struct Lease {
    bool held = false;
    uint64_t revision = 0;    // of the key, as this server last wrote it
    double valid_until = 0;   // SteadySeconds(): it may have expired after this
    double wanted_until = 0;  // SteadySeconds(): let go after this
    std::string owner;        // as last seen
    // Held, then not renewed in time (NATS slow or away): not held, but not
    // lost either until another server is found to own it.
    bool lapsed = false;
    bool lost = false;  // found owned by another server (in Run's copy)
  };

  const LeaseOptions options_;
  __jsCtx* js_ = nullptr;
  __kvStore* kv_ = nullptr;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  bool asked_ = false;  // a session not held was asked for: try now
  std::map<std::string, Lease> leases_;
  std::vector<std::string> lost_;
  std::thread thread_;
};

}  // namespace posewatch
