#pragma once
// The session relay on core NATS (docs/cluster.md, "Viewers on any server"):
// what a session's capture server shows its viewers goes to
// pw.out.<session>, and acknowledgements made elsewhere to pw.ack.<session>.
// Poses are not kept: a viewer that was not listening missed them, as on
// one server. Each message carries its server's name, so none comes back to it.

#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include "server/cluster/nats_connection.h"
#include "server/session/session_relay.h"

namespace posewatch {

class NatsRelay : public SessionRelay {
 public:
  using Logger = std::function<void(const std::string&)>;
  // NAME: this server's (--nats-name). CONNECTION outlives the relay; LOG
  // is told of messages refused (on the library's threads).
  NatsRelay(NatsConnection& connection, std::string name, Logger log);

  void Publish(const std::string& session, std::string_view encoded) override;
  Status Acknowledge(const std::string& session, const std::string& to, const wire::AlertAck& ack,
                     const std::string& by) override;
  Result<std::unique_ptr<Feed>> Follow(const std::string& session,
                                       std::function<void(Relayed)> on) override;

  // Messages followed and refused: not an envelope, or not one a relay carries.
  uint64_t refused() const { return refused_.load(); }

  static constexpr const char* kByHeader = "pw-by";  // who acknowledged, on pw.ack
  static constexpr const char* kToHeader = "pw-to";  // the server it is for, on pw.ack

 private:
  class Subscription;
  // ENCODED: an envelope's bytes; TO and BY: an acknowledgement's headers
  // (none elsewhere). An error (logged, the first of each thousand) when the
  // library would not take it.
  Status Send(const std::string& subject, std::string_view encoded, const std::string& to,
              const std::string& by);

  NatsConnection& connection_;
  const std::string name_;
  Logger log_;
  std::atomic<uint64_t> refused_{0};
  std::atomic<uint64_t> unsent_{0};  // publishes the library refused (logged: the first of 1,000)
};

}  // namespace posewatch
