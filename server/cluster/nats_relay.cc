#include "server/cluster/nats_relay.h"

#include <nats/nats.h>

#include <mutex>
#include <optional>
#include <vector>

#include "common/util/log_text.h"
#include "proto/framing.h"

namespace posewatch {
namespace {

constexpr size_t kMaxBy = 128;  // a credential's name, as the server that checked it sent it

std::string OutSubject(const std::string& session) {
  return "pw.out." + SubjectToken(session);
}
std::string AckSubject(const std::string& session) {
  return "pw.ack." + SubjectToken(session);
}

}  // namespace

// One Follow: its two subscriptions, and what they deliver to (kept alive
// by the library until it has delivered its last message; a follower that
// falls behind loses old poses, not its place). Never destroyed from inside
// ON: it waits for ON to return (and would hold up one of the library's
// shared delivery threads).
class NatsRelay::Subscription : public SessionRelay::Feed {
 public:
  struct Target {
    NatsRelay* relay;
    std::function<void(Relayed)> on;
    std::mutex mutex;  // held while ON runs: once the feed is gone, it never does
    bool gone = false;
  };
  explicit Subscription(std::shared_ptr<Target> target) : target_(std::move(target)) {}
  ~Subscription() override {
    {
      std::lock_guard lock(target_->mutex);
      target_->gone = true;
    }
    for (natsSubscription* sub : subs_) {
      natsSubscription_Unsubscribe(sub);
      natsSubscription_Destroy(sub);
    }
  }

  Status Add(natsConnection* nc, const std::string& subject, bool acks) {
    Result<natsSubscription*> sub =
        SubscribeHeld(nc, subject, acks ? &OnMessage<true> : &OnMessage<false>, target_);
    if (!sub) return sub.error();
    subs_.push_back(*sub);
    return {};
  }

 private:
  template <bool kAcks>
  static void OnMessage(natsConnection*, natsSubscription*, natsMsg* msg, void* closure) {
    Target& t = HeldBy<Target>(closure);
    // Held throughout: once the feed is gone, neither ON nor the relay (which
    // may be gone after it) is used.
    std::lock_guard lock(t.mutex);
    if (t.gone) return natsMsg_Destroy(msg);
    Result<std::optional<Relayed>> r = Check(*t.relay, msg, kAcks);
    natsMsg_Destroy(msg);
    if (!r) {
      // The first of each thousand: a publisher gone wrong does not fill the log.
      if (t.relay->refused_.fetch_add(1) % 1000 == 0) t.relay->log_(r.error().message);
      return;
    }
    if (*r) t.on(std::move(**r));
  }

  // What MSG relays (none: this server's own, not relayed back), or why it is refused.
  static Result<std::optional<Relayed>> Check(const NatsRelay& relay, natsMsg* msg, bool acks) {
    const std::string server = ServerOf(msg);
    if (!server.empty() && relay.name_ == server) return std::optional<Relayed>();
    if (acks) {
      // For another server (which raised the alert): not this one's to apply.
      const char* to = nullptr;
      if (natsMsgHeader_Get(msg, kToHeader, &to) == NATS_OK && relay.name_ != to) {
        return std::optional<Relayed>();
      }
    }
    const std::string where = std::string("NATS: a message on ") + natsMsg_GetSubject(msg) +
                              " from " + LogText(server.empty() ? "no server" : server, 64);
    if (server.empty()) return Error{where + " refused: no server name"};
    Relayed r;
    r.from = server;
    const int size = natsMsg_GetDataLength(msg);
    if (static_cast<size_t>(size) > kMaxFrameBytes) {
      return Error{where + " refused: " + std::to_string(size) + " bytes"};
    }
    if (!r.message.ParseFromArray(natsMsg_GetData(msg), size)) {
      return Error{where + " refused: not a posewatch envelope"};
    }
    const auto kind = r.message.body_case();
    if (acks) {
      const char* by = nullptr;
      const char* to = nullptr;
      if (kind != wire::Envelope::kAlertAck || natsMsgHeader_Get(msg, kByHeader, &by) != NATS_OK ||
          !*by || std::string_view(by).size() > kMaxBy ||
          natsMsgHeader_Get(msg, kToHeader, &to) != NATS_OK) {
        return Error{where + " refused: not an alert acknowledgement with who made it, for whom"};
      }
      r.by = by;
    } else if (kind != wire::Envelope::kPose && kind != wire::Envelope::kStatus &&
               kind != wire::Envelope::kAlert) {
      return Error{where + " refused: message " + std::to_string(kind) +
                   " is not a pose, status or alert"};
    }
    return std::optional<Relayed>(std::move(r));
  }

  std::shared_ptr<Target> target_;
  std::vector<natsSubscription*> subs_;
};

NatsRelay::NatsRelay(NatsConnection& connection, std::string name, Logger log)
    : connection_(connection), name_(std::move(name)), log_(std::move(log)) {}

Status NatsRelay::Send(const std::string& subject, std::string_view encoded, const std::string& to,
                       const std::string& by) {
  Status s = PublishWith(connection_.get(), subject, encoded,
                         {{kServerHeader, name_}, {kToHeader, to}, {kByHeader, by}});
  // The first of each thousand: a NATS away for long does not fill the log.
  if (!s && unsent_.fetch_add(1) % 1000 == 0) log_(s.error().message);
  return s;
}

void NatsRelay::Publish(const std::string& session, std::string_view encoded) {
  (void)Send(OutSubject(session), encoded, "", "");  // poses go on; the failure is logged
}

Status NatsRelay::Acknowledge(const std::string& session, const std::string& to,
                              const wire::AlertAck& ack, const std::string& by) {
  // Kept while reconnecting, it could reach the server that raised the
  // alert after the viewer was told it had not: refused instead.
  if (natsConnection_Status(connection_.get()) != NATS_CONN_STATUS_CONNECTED) {
    return Error{"NATS is not connected at this server: acknowledge again once it is"};
  }
  wire::Envelope e;
  *e.mutable_alert_ack() = ack;
  return Send(AckSubject(session), e.SerializeAsString(), to, by.substr(0, kMaxBy));
}

Result<std::unique_ptr<SessionRelay::Feed>> NatsRelay::Follow(const std::string& session,
                                                              std::function<void(Relayed)> on) {
  auto target = std::make_shared<Subscription::Target>();
  target->relay = this;
  target->on = std::move(on);
  auto feed = std::make_unique<Subscription>(target);
  if (Status s = feed->Add(connection_.get(), OutSubject(session), false); !s) return s.error();
  if (Status s = feed->Add(connection_.get(), AckSubject(session), true); !s) return s.error();
  return std::unique_ptr<Feed>(std::move(feed));
}

}  // namespace posewatch
