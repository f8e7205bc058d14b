#pragma once
// Credential counts on core NATS (docs/cluster.md, "Viewers on any server"):
// each server says its open connections per credential on pw.conns once a
// second, a line "ID COUNT" each, with its name in the header pw-server.

#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include "server/cluster/nats_connection.h"
#include "server/net/credential_counts.h"

namespace posewatch {

class NatsCredentialCounts : public CredentialCounts {
 public:
  using Logger = std::function<void(const std::string&)>;
  // NAME: this server's (--nats-name: 1-128 bytes, or an error). CONNECTION
  // outlives this; LOG is told of messages refused (on the library's threads).
  static Result<std::unique_ptr<NatsCredentialCounts>> Create(NatsConnection& connection,
                                                              std::string name, Logger log);
  ~NatsCredentialCounts() override;
  NatsCredentialCounts(const NatsCredentialCounts&) = delete;
  NatsCredentialCounts& operator=(const NatsCredentialCounts&) = delete;

  void Share(const std::map<std::string, uint32_t>& open) override;
  uint32_t Elsewhere(const std::string& credential) override;
  uint64_t refused() const;  // messages refused: not a count of a named server

  static constexpr const char* kSubject = "pw.conns";

 private:
  struct Heard;  // what the library's threads write, shared with them
  NatsCredentialCounts(NatsConnection& connection, std::shared_ptr<Heard> heard)
      : connection_(connection), heard_(std::move(heard)) {}
  static void OnMessage(__natsConnection*, __natsSubscription*, __natsMsg* msg, void* closure);

  NatsConnection& connection_;
  std::shared_ptr<Heard> heard_;
  __natsSubscription* subscription_ = nullptr;
  std::atomic<uint64_t> unsent_{0};
};

}  // namespace posewatch
