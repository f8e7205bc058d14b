#pragma once
// The capture node's link to the server: connects (and reconnects with
// back-off), says hello with the session, token and spool run, sends the
// spool's samples in order in batches, and drops them as acknowledgements
// arrive. After a reconnect it resends whatever was not acknowledged; the
// server ignores what it already has. Runs on the caller's io_context.

#include <memory>
#include <optional>

#include "capture_node/uplink/spool.h"
#include "common/sensors/sensor_input.h"
#include "proto/client_connection.h"

namespace posewatch {

struct UplinkOptions {
  std::vector<ServerAddress> servers;  // tried in turn (ClientOptions)
  std::string session;
  std::string token;
  std::string client_name = "posewatch-capture";
  SiteMask sites;  // the remotes worn (none: the server's default set)
  size_t batch_samples = 50;
  // Samples sent and not yet acknowledged; the server acknowledges what it
  // has synced to disk, twice a second by default (its --sync-interval).
  size_t samples_in_flight = 4000;
  double heartbeat_seconds = 1.0;
  double dead_after_seconds = 5.0;  // nothing heard for this long: reconnect
  double max_backoff_seconds = 4.0;
};

// The sites a hello declares: the remotes WORN, and any site whose samples
// still wait in the spool (a node restarted with a remote fewer must still
// deliver them). None when WORN is none (the server's default set).
SiteMask HelloSites(const SiteMask& worn, const std::deque<wire::SensorSample>& pending);

class Uplink {
 public:
  using Logger = std::function<void(const std::string&)>;
  Uplink(asio::io_context& io, UplinkOptions options, Spool* spool, Logger log);

  void Start();
  // New samples are in the spool.
  void Notify();
  // The source has ended: once everything is sent, tell the server.
  void FinishTake();
  // The end of the take was acknowledged and nothing is pending.
  bool done() const { return done_; }
  // The server refused the node (token, version, session), or another device
  // sends under its credential: do not retry; the spool keeps the samples.
  const std::optional<std::string>& refused() const { return refused_; }
  int connections() const { return link_.connections(); }

 private:
  wire::Envelope Hello() const;
  bool OnDown(const std::string& why, double retry_in);
  void OnMessage(const wire::Envelope& message);
  void Refused(const Status& why);
  void Pump();

  UplinkOptions options_;
  Spool* spool_;
  Logger log_;
  bool welcomed_ = false;
  size_t sent_ = 0;  // pending samples already written on this connection
  bool finishing_ = false, end_sent_ = false, done_ = false;
  std::optional<std::string> refused_;
  ClientConnection link_;  // last: it goes first, before what its handlers use
};

}  // namespace posewatch
