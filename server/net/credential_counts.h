#pragma once
// How many connections each credential holds at the cluster's other
// servers, so that the connections a credential may hold are counted over
// the cluster, not per server (docs/cluster.md). No NATS here:
// server/cluster/nats_credential_counts.* implements it.

#include <cstdint>
#include <map>
#include <string>

namespace posewatch {

class CredentialCounts {
 public:
  // Each server says its counts once a second (with its tick); one not
  // heard from for this long counts for none (it died, or lost NATS).
  static constexpr double kForgetSeconds = 3;

  virtual ~CredentialCounts() = default;
  // This server's open connections per credential id (those with any), for
  // the other servers; said about once a second.
  virtual void Share(const std::map<std::string, uint32_t>& open) = 0;
  // CREDENTIAL's open connections at the other servers, as each last said
  // (a server silent for a few seconds counts for none).
  virtual uint32_t Elsewhere(const std::string& credential) = 0;
};

}  // namespace posewatch
