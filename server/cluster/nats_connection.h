#pragma once
// One connection to a NATS cluster with JetStream, shared by the cluster's
// parts in a server (the sample stream, the session leases): it reconnects
// by itself for ever; each part makes its own JetStream context on it.

#include <initializer_list>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/util/result.h"

struct __natsConnection;
struct __natsSubscription;
struct __natsMsg;

namespace posewatch {

class NatsConnection {
 public:
  // The first of URLS (nats://HOST:PORT) that answers; an error names them all and why.
  static Result<std::unique_ptr<NatsConnection>> Connect(const std::vector<std::string>& urls);
  ~NatsConnection();
  NatsConnection(const NatsConnection&) = delete;
  NatsConnection& operator=(const NatsConnection&) = delete;

  // Whether JetStream answers on it: not yet while a new cluster elects its
  // leader, or when the node has no JetStream.
  Status JetStreamAnswers() const;

  __natsConnection* get() const { return connection_; }
  const std::string& urls() const { return urls_; }  // for messages

 private:
  NatsConnection() = default;
  __natsConnection* connection_ = nullptr;
  std::string urls_;
};

// The NATS library's words for status S, with its last error's.
std::string NatsWhy(int s);

// SESSION_ID as one token of a subject: its dots (a subject's separator) as
// '~', which no id has.
std::string SubjectToken(std::string session_id);

// Every message between the servers names the one it is from (its
// --nats-name), so that none is taken back by its own sender.
inline constexpr const char* kServerHeader = "pw-server";
inline constexpr size_t kMaxServerName = 128;
// MSG's server, or "" when it names none usable (none, empty, too long).
std::string ServerOf(__natsMsg* msg);

// Publishes DATA on SUBJECT with HEADERS (those with an empty value left
// out), buffered by the library and kept while it reconnects.
Status PublishWith(__natsConnection* connection, const std::string& subject, std::string_view data,
                   std::initializer_list<std::pair<const char*, std::string_view>> headers);

// A subscription delivering to a TARGET that the library keeps alive until
// it has delivered its last message (Unsubscribe does not wait for one in
// flight); ON gets the closure, which HeldBy turns back into the target.
// At most 4,096 messages (16 MiB) wait for a follower that falls behind;
// beyond that the library drops.
using NatsHandler = void (*)(__natsConnection*, __natsSubscription*, __natsMsg*, void*);
Result<__natsSubscription*> SubscribeHeld(__natsConnection* connection, const std::string& subject,
                                          NatsHandler on, std::shared_ptr<void> target);
template <class T>
T& HeldBy(void* closure) {
  return *static_cast<T*>(static_cast<std::shared_ptr<void>*>(closure)->get());
}

}  // namespace posewatch
