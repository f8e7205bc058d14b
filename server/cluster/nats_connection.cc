#include "server/cluster/nats_connection.h"

#include <nats/nats.h>

#include <algorithm>

namespace posewatch {
namespace {

constexpr int kDeliveryThreads = 8;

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
