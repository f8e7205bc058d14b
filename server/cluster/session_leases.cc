#include "server/cluster/session_leases.h"

#include <nats/nats.h>

#include <algorithm>
#include <chrono>

#include "common/util/steady_seconds.h"

namespace posewatch {
namespace {

constexpr const char* kBucket = "pw_owners";

// A key may not start or end with a dot, which an id may: dots become '='
// (which no id has).
std::string Key(std::string session) {
  std::replace(session.begin(), session.end(), '.', '=');
  return session;
}

}  // namespace

Result<std::unique_ptr<SessionLeases>> SessionLeases::Create(NatsConnection& connection,
                                                             const LeaseOptions& options,
                                                             bool* lasting) {
  if (lasting) *lasting = true;  // until it is NATS that fails
  if (options.lease_seconds < 3 * options.renew_seconds) {
    return Error{"a lease of " + std::to_string(options.lease_seconds) +
                 " s is too short to be renewed every " + std::to_string(options.renew_seconds) +
                 " s (at least three renewals)"};
  }
  std::unique_ptr<SessionLeases> self(new SessionLeases(options));
  if (lasting) *lasting = false;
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
  if (s != NATS_OK) s = js_KeyValue(&self->kv_, self->js_, kBucket);  // made by another server
  if (s != NATS_OK) {
    return Error{"NATS at " + connection.urls() + ": cannot make the key-value bucket " + kBucket +
                 ": " + NatsWhy(s)};
  }
  // Every server must let a dead one's sessions go after the same time.
  kvStatus* status = nullptr;
  if (kvStore_Status(&status, self->kv_) == NATS_OK) {
    const int64_t ttl = kvStatus_TTL(status);
    kvStatus_Destroy(status);
    if (ttl != config.TTL) {
      if (lasting) *lasting = true;
      return Error{"NATS at " + connection.urls() + ": bucket " + kBucket + " has leases of " +
                   std::to_string(ttl / 1e9) + " s, this server asks for " +
                   std::to_string(options.lease_seconds) +
                   " s: give every server the same --nats-lease"};
    }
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
  const double now = SteadySeconds();
  lease.wanted_until = now + options_.keep_seconds;
  // Not renewed in time (NATS slow or gone): another server may own it by now.
  const bool held = lease.held && now < lease.valid_until;
  if (!held) {
    asked_ = true;
    wake_.notify_one();
  }
  return held;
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
    // Decided under the lock, done outside it: the bucket's calls may wait
    // for a NATS that does not answer, and Holds must not.
    std::map<std::string, Lease> work = leases_;
    lock.unlock();
    for (auto& [session, lease] : work) {
      const double now = SteadySeconds();
      if (now > lease.wanted_until) continue;  // let go: not renewed, it expires
      const std::string key = Key(session);
      // Held until a lease after this write began, less a renewal (the TTL
      // counts from when NATS took it, a little later).
      const double valid_until = now + options_.lease_seconds - options_.renew_seconds;
      uint64_t revision = 0;
      bool wrote = false;
      if (lease.held) {
        // At the revision this server wrote: refused when another owner wrote since.
        const natsStatus s = kvStore_UpdateString(&revision, kv_, key.c_str(),
                                                  options_.owner.c_str(), lease.revision);
        wrote = s == NATS_OK;
        if (!wrote && NatsWhy(s).find("wrong last sequence") != std::string::npos) {
          // Refused: another owner wrote since, unless the write was this
          // server's own, applied though its answer was lost.
          // Refused, but the key not read (NATS slow, or it expired): lapsed, not lost.
          kvEntry* entry = nullptr;
          const natsStatus got = kvStore_Get(&entry, kv_, key.c_str());
          if (got == NATS_OK && kvEntry_ValueString(entry) == options_.owner) {
            lease.revision = kvEntry_Revision(entry);
          } else if (got == NATS_OK) {
            lease.valid_until = 0;
            lease.lost = true;
          } else {
            // Gone (expired), or not read: lapsed, and taken again if it is ours or free.
            lease.valid_until = 0;
          }
          kvEntry_Destroy(entry);
        }
      } else if (kvStore_CreateString(&revision, kv_, key.c_str(), options_.owner.c_str()) ==
                 NATS_OK) {
        wrote = true;
      } else {
        kvEntry* entry = nullptr;
        if (kvStore_Get(&entry, kv_, key.c_str()) == NATS_OK) {
          lease.owner = kvEntry_ValueString(entry);
          // This server's own, let go and not expired yet: taken back at once.
          wrote = lease.owner == options_.owner &&
                  kvStore_UpdateString(&revision, kv_, key.c_str(), options_.owner.c_str(),
                                       kvEntry_Revision(entry)) == NATS_OK;
          // Lapsed, and another server took it meanwhile.
          lease.lost = lease.lapsed && lease.owner != options_.owner;
          kvEntry_Destroy(entry);
        }
      }
      if (wrote) {
        lease.held = true;
        lease.lapsed = false;
        lease.revision = revision;
        lease.valid_until = valid_until;
        lease.owner = options_.owner;
      } else if (lease.held && SteadySeconds() >= lease.valid_until) {
        // Not renewed in time: no new capture link is taken on it. The one
        // there stays (a node has one link: it is not at another server), unless
        // another server is found to own the session.
        lease.held = false;
        lease.lapsed = !lease.lost;
      }
      if (lease.lost) lease.lapsed = false;
    }
    lock.lock();
    for (auto& [session, lease] : work) {
      auto it = leases_.find(session);
      if (it == leases_.end()) continue;
      if (SteadySeconds() > it->second.wanted_until) {
        leases_.erase(it);
        continue;
      }
      if (lease.lost) lost_.push_back(session);
      it->second.held = lease.held;
      it->second.lapsed = lease.lapsed;
      it->second.revision = lease.revision;
      it->second.valid_until = lease.valid_until;
      it->second.owner = lease.owner;
    }
  }
}

}  // namespace posewatch
