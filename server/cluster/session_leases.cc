#include "server/cluster/session_leases.h"

#include <nats/nats.h>

#include <chrono>

#include "common/util/steady_seconds.h"

namespace posewatch {
namespace {

constexpr const char* kBucket = "pw_owners";

}  // namespace

Result<std::unique_ptr<SessionLeases>> SessionLeases::Create(NatsConnection& connection,
                                                             const LeaseOptions& options) {
  std::unique_ptr<SessionLeases> self(new SessionLeases(options));
  natsStatus s = natsConnection_JetStream(&self->js_, connection.get(), nullptr);
  if (s != NATS_OK) {
    return Error{"NATS at " + connection.urls() + ": no JetStream context: " + NatsWhy(s)};
  }
  kvConfig config;
  kvConfig_Init(&config);
  config.Bucket = kBucket;
  config.History = 1;
  config.TTL = static_cast<int64_t>(options.lease_seconds * 1e9);  // the stream's MaxAge, in ns
  config.StorageType = js_FileStorage;
  config.Replicas = options.replicas;
  s = js_CreateKeyValue(&self->kv_, self->js_, &config);
  // Made by another server already: the same settings, or this one's are refused.
  if (s != NATS_OK) s = js_KeyValue(&self->kv_, self->js_, kBucket);
  if (s != NATS_OK) {
    return Error{"NATS at " + connection.urls() + ": cannot make the key-value bucket " + kBucket +
                 ": " + NatsWhy(s)};
  }
  self->thread_ = std::thread([p = self.get()] { p->Run(); });
  return self;
}

SessionLeases::~SessionLeases() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
  kvStore_Destroy(kv_);
  jsCtx_Destroy(js_);
}

bool SessionLeases::Holds(const std::string& session) {
  std::lock_guard lock(mutex_);
  Lease& lease = leases_[session];
  lease.wanted_until = SteadySeconds() + options_.keep_seconds;
  if (!lease.held) {
    asked_ = true;
    wake_.notify_one();
  }
  return lease.held;
}

std::string SessionLeases::Owner(const std::string& session) {
  std::lock_guard lock(mutex_);
  auto it = leases_.find(session);
  return it == leases_.end() ? "" : it->second.owner;
}

std::vector<std::string> SessionLeases::Lost() {
  std::lock_guard lock(mutex_);
  return std::exchange(lost_, {});
}

void SessionLeases::Run() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    wake_.wait_for(lock, std::chrono::duration<double>(options_.renew_seconds),
                   [this] { return stop_ || asked_; });
    if (stop_) break;
    asked_ = false;
    const double now = SteadySeconds();
    // Decided under the lock, done outside it: the bucket's calls may wait
    // for a NATS that does not answer, and Holds must not.
    std::map<std::string, Lease> work = leases_;
    lock.unlock();
    for (auto& [session, lease] : work) {
      if (now > lease.wanted_until) continue;  // let go: not renewed, it expires
      uint64_t revision = 0;
      if (lease.held) {
        // At the revision this server wrote: refused when another owner wrote since.
        lease.held = kvStore_UpdateString(&revision, kv_, session.c_str(), options_.owner.c_str(),
                                          lease.revision) == NATS_OK;
      } else if (kvStore_CreateString(&revision, kv_, session.c_str(), options_.owner.c_str()) ==
                 NATS_OK) {
        lease.held = true;
      } else {
        kvEntry* entry = nullptr;
        if (kvStore_Get(&entry, kv_, session.c_str()) == NATS_OK) {
          lease.owner = kvEntry_ValueString(entry);
          // This server's own, let go and not expired yet: taken back at once.
          lease.held = lease.owner == options_.owner &&
                       kvStore_UpdateString(&revision, kv_, session.c_str(), options_.owner.c_str(),
                                            kvEntry_Revision(entry)) == NATS_OK;
          kvEntry_Destroy(entry);
        }
        if (!lease.held) continue;
      }
      if (lease.held) {
        lease.revision = revision;
        lease.owner = options_.owner;
      }
    }
    lock.lock();
    for (auto& [session, lease] : work) {
      auto it = leases_.find(session);
      if (it == leases_.end()) continue;
      if (SteadySeconds() > it->second.wanted_until) {
        leases_.erase(it);
        continue;
      }
      if (it->second.held && !lease.held) lost_.push_back(session);
      it->second.held = lease.held;
      it->second.revision = lease.revision;
      it->second.owner = lease.owner;
    }
  }
}

}  // namespace posewatch
