#include "server/cluster/nats_connection.h"

#include <nats/nats.h>

#include <algorithm>

namespace posewatch {
namespace {

constexpr int kDeliveryThreads = 8;
constexpr int kPendingMessages = 4096, kPendingBytes = 16 << 20;

void ReleaseHeld(void* closure) {
  delete static_cast<std::shared_ptr<void>*>(closure);
}

}  // namespace

std::string NatsWhy(int s) {
  std::string why = natsStatus_GetText(static_cast<natsStatus>(s));
  natsStatus last_status;
  if (const char* last = nats_GetLastError(&last_status); last && *last)
    why += std::string(": ") + last;
  return why;
}

std::string SubjectToken(std::string session_id) {
  std::replace(session_id.begin(), session_id.end(), '.', '~');
  return session_id;
}

std::string ServerOf(natsMsg* msg) {
  const char* server = nullptr;
  if (natsMsgHeader_Get(msg, kServerHeader, &server) != NATS_OK || !server) return "";
  const std::string_view name(server);
  return name.size() <= kMaxServerName ? std::string(name) : "";
}

Status PublishWith(natsConnection* connection, const std::string& subject, std::string_view data,
                   std::initializer_list<std::pair<const char*, std::string_view>> headers) {
  natsMsg* msg = nullptr;
  natsStatus s =
      natsMsg_Create(&msg, subject.c_str(), nullptr, data.data(), static_cast<int>(data.size()));
  for (const auto& [name, value] : headers) {
    if (s == NATS_OK && !value.empty())
      s = natsMsgHeader_Set(msg, name, std::string(value).c_str());
  }
  // It writes from a thread of its own unless its buffer is full.
  if (s == NATS_OK) s = natsConnection_PublishMsg(connection, msg);
  natsMsg_Destroy(msg);
  if (s != NATS_OK) return Error{"NATS: cannot publish to " + subject + ": " + NatsWhy(s)};
  return {};
}

Result<natsSubscription*> SubscribeHeld(natsConnection* connection, const std::string& subject,
                                        NatsHandler on, std::shared_ptr<void> target) {
  // One reference for the library, given back once it delivers no more.
  auto* held = new std::shared_ptr<void>(std::move(target));
  natsSubscription* sub = nullptr;
  natsStatus s = natsConnection_Subscribe(&sub, connection, subject.c_str(), on, held);
  if (s != NATS_OK) {
    delete held;
    return Error{"NATS: cannot follow " + subject + ": " + NatsWhy(s)};
  }
  s = natsSubscription_SetOnCompleteCB(sub, &ReleaseHeld, held);
  if (s != NATS_OK) {
    // The reference is not given back: a message may be in flight with it.
    natsSubscription_Unsubscribe(sub);
    natsSubscription_Destroy(sub);
    return Error{"NATS: cannot follow " + subject + ": " + NatsWhy(s)};
  }
  s = natsSubscription_SetPendingLimits(sub, kPendingMessages, kPendingBytes);
  if (s != NATS_OK) {
    natsSubscription_Unsubscribe(sub);
    natsSubscription_Destroy(sub);
    return Error{"NATS: cannot follow " + subject + ": " + NatsWhy(s)};
  }
  return sub;
}

Result<std::unique_ptr<NatsConnection>> NatsConnection::Connect(
    const std::vector<std::string>& urls) {
  std::unique_ptr<NatsConnection> self(new NatsConnection);
  std::vector<const char*> servers;
  for (const std::string& url : urls) {
    servers.push_back(url.c_str());
    self->urls_ += (self->urls_.empty() ? "" : ", ") + url;
  }
  if (servers.empty()) return Error{"NATS: no server URL given"};
  natsOptions* options = nullptr;
  natsStatus s = natsOptions_Create(&options);
  if (s == NATS_OK)
    s = natsOptions_SetServers(options, servers.data(), static_cast<int>(servers.size()));
  // Lost mid-take: retried for ever; meanwhile nothing is acknowledged.
  if (s == NATS_OK) s = natsOptions_SetMaxReconnect(options, -1);
  if (s == NATS_OK) s = natsOptions_SetReconnectWait(options, 500);
  if (s == NATS_OK) s = natsOptions_SetTimeout(options, 2000);
  // A server's own relayed poses would come back to it only to be dropped.
  if (s == NATS_OK) s = natsOptions_SetNoEcho(options, true);
  // Each followed session subscribes twice; with a thread per subscription
  // (the library's default) 100 sessions would cost 200 threads. Delivery
  // only hands a message to the session's inbox, so a pool serves all, each
  // subscription's messages still in order. The relay bench showed no cost
  // with 8 (docs/benchmarks.md).
  if (s == NATS_OK) s = nats_SetMessageDeliveryPoolSize(kDeliveryThreads);
  if (s == NATS_OK) s = natsOptions_UseGlobalMessageDelivery(options, true);
  if (s == NATS_OK) s = natsConnection_Connect(&self->connection_, options);
  natsOptions_Destroy(options);
  if (s != NATS_OK) return Error{"NATS at " + self->urls_ + ": cannot connect: " + NatsWhy(s)};
  return self;
}

Status NatsConnection::JetStreamAnswers() const {
  jsCtx* js = nullptr;
  jsAccountInfo* info = nullptr;
  jsErrCode code = static_cast<jsErrCode>(0);
  natsStatus s = natsConnection_JetStream(&js, connection_, nullptr);
  if (s == NATS_OK) s = js_GetAccountInfo(&info, js, nullptr, &code);
  jsAccountInfo_Destroy(info);
  jsCtx_Destroy(js);
  if (s != NATS_OK) return Error{"NATS at " + urls_ + ": JetStream does not answer: " + NatsWhy(s)};
  return {};
}

NatsConnection::~NatsConnection() {
  natsConnection_Destroy(connection_);
}

}  // namespace posewatch
