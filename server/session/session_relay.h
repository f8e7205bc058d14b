#pragma once
// What the server with a patient's capture node shows its viewers, relayed
// to the viewers of that patient on the cluster's other servers, and their
// alert acknowledgements back (docs/cluster.md, "Viewers on any server").
// No NATS here: server/cluster/nats_relay.* implements it.

#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "common/util/result.h"
#include "proto/posewatch.pb.h"

namespace posewatch {

// One relayed message from server FROM: a pose, a status or an alert of the
// session, or (BY set) an acknowledgement made by BY at FROM of an alert this
// server raised (its id here).
struct Relayed {
  wire::Envelope message;
  std::string from;
  std::string by;
};

class SessionRelay {
 public:
  virtual ~SessionRelay() = default;
  // To the other servers' viewers of SESSION: a pose, a status or an alert,
  // ENCODED (the envelope's bytes, as the session's own viewers were sent them).
  virtual void Publish(const std::string& session, std::string_view encoded) = 0;
  // To server TO, which raised the alert (ACK has its id there): clinic
  // staff BY acknowledged or closed it. An error when it cannot be sent now.
  virtual Status Acknowledge(const std::string& session, const std::string& to,
                             const wire::AlertAck& ack, const std::string& by) = 0;

  // What other servers relay of one session, while it is open.
  class Feed {
   public:
    virtual ~Feed() = default;  // nothing is delivered once it is gone
  };
  // Delivers what the other servers relay of SESSION to ON, on any thread,
  // checked: only the kinds above, never this server's own, and only the
  // acknowledgements meant for it.
  virtual Result<std::unique_ptr<Feed>> Follow(const std::string& session,
                                               std::function<void(Relayed)> on) = 0;
};

}  // namespace posewatch
