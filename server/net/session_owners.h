#pragma once
// Which server owns a session's capture node, when several share one
// replicated stream (docs/cluster.md): exactly one at a time. No NATS here:
// server/cluster/session_leases.* implements it.

#include <string>
#include <vector>

namespace posewatch {

class SessionOwners {
 public:
  virtual ~SessionOwners() = default;
  // Whether this server owns SESSION now (and keeps it, while asked). When
  // it does not, it tries to take it, on a thread of its own: a capture node
  // refused meanwhile comes back. Never blocks.
  virtual bool Holds(const std::string& session) = 0;
  // Who owns SESSION as last seen, for messages ("" when unknown).
  virtual std::string Owner(const std::string& session) = 0;
  // The sessions this server owned and lost since the last call: another
  // server owns them now, so their capture links must go.
  virtual std::vector<std::string> Lost() = 0;
};

}  // namespace posewatch
