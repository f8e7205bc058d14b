#pragma once
// One connection to a NATS cluster with JetStream, shared by the cluster's
// parts in a server (the sample stream, the session leases): it reconnects
// by itself for ever; each part makes its own JetStream context on it.

#include <memory>
#include <string>
#include <vector>

#include "common/util/result.h"

struct __natsConnection;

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

}  // namespace posewatch
