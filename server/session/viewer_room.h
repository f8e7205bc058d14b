#pragma once
// The viewers of one patient (Asio's chat room): each gets the skeleton and
// the open alerts when it joins, then every pose, alert and status through
// its bounded queue. Alerts are stored in the history before anyone sees
// them, and so are acknowledgements. On the io_context's thread.

#include <atomic>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>

#include "proto/framed_socket.h"
#include "server/history/history_store.h"

namespace posewatch {

// A stored alert as viewers receive it.
void AlertRowToWire(const AlertRow& row, wire::Alert* out);

class ViewerRoom {
 public:
  using Logger = std::function<void(const std::string&)>;
  // SKELETON: the message every viewer gets first. HISTORY (optional,
  // outlives the room): the alerts still open are shown again.
  ViewerRoom(std::string session_id, wire::Envelope skeleton, HistoryStore* history, Logger log);

  // MAY_ACKNOWLEDGE: a clinic credential (the welcome tells the viewer).
  // STATUS: the session's, sent to it after the alerts.
  void Add(std::shared_ptr<FramedSocket> socket, bool may_acknowledge, wire::Envelope* status);
  void Remove(FramedSocket* socket);
  size_t size() const { return viewers_.size(); }

  // Stored (as RECORDING_ID's, 0: none), then shown to every viewer; the
  // informational ones are not kept for viewers that join later.
  void Raise(const AlertEvent& event, int64_t recording_id);
  // Clinic staff BY acknowledge or close an alert; every viewer sees the
  // change. An error (nothing changed) when the history cannot store it.
  Status Acknowledge(const wire::AlertAck& ack, const std::string& by);
  // Serialised once for all.
  void Broadcast(const wire::Envelope& message, bool droppable);
  // To VIEWER alone, if it is still one of the room's.
  void Tell(FramedSocket* viewer, const wire::Envelope& message);
  // Every message the room broadcasts of its own (poses, alerts and their
  // acknowledgements, status) is handed to OUT too: the cluster's relay.
  // ENCODED: the envelope's bytes (unframed), encoded once for both.
  using RelayOut = std::function<void(const wire::Envelope&, std::string_view encoded)>;
  void RelayTo(RelayOut out) { relay_to_ = std::move(out); }
  // A pose, status or alert of the session from server FROM, the one with
  // its capture node (SessionRelay), shown as it came. Its status stands in
  // for the room's own while such statuses keep coming. Its alerts get ids
  // of this room's: another server's history numbers its own.
  void ShowRelayed(const wire::Envelope& message, const std::string& from);
  // Whether the session's status is relayed (one came in the last seconds).
  bool relaying() const;
  // The capture node is here now: the room's own status counts again.
  void StopRelaying() { relayed_status_.reset(); }
  // The relay is no longer followed: what it brought is not kept up to date.
  void ForgetRelayed();
  // Where the relayed alert this room's viewers know as ID was raised: the
  // server, and the alert's id there (none: not a relayed alert).
  struct AlertOrigin {
    std::string server;
    uint64_t id = 0;
  };
  std::optional<AlertOrigin> RelayedAlert(uint64_t id) const;
  // Poses the viewers' full queues dropped to make room, all broadcasts
  // together (any thread).
  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  // A closed activity, for the status's recent ones.
  void RememberSegment(const ActivitySegment& segment);
  // Adds the room's part (viewers, recent activities) to STATUS and sends it
  // to ONLY, or to everyone.
  void SendStatus(wire::Envelope* status, FramedSocket* only);

 private:
  void Send(const wire::Envelope& message, bool droppable);  // to every viewer
  void SendFrame(const std::shared_ptr<std::string>& frame, bool droppable);
  // The relayed status, with this room's viewer count.
  wire::Envelope RelayedStatus() const;
  const std::string id_;
  const wire::Envelope skeleton_;
  HistoryStore* history_;
  Logger log_;
  std::set<std::shared_ptr<FramedSocket>> viewers_;
  std::map<uint64_t, wire::Envelope> alerts_;  // open and acknowledged, by id
  // Ids for alerts the history does not hold (none, or it could not write):
  // far above its row ids, so they never collide with one.
  static constexpr uint64_t kFirstUnstoredAlert = uint64_t{1} << 62;
  uint64_t next_unstored_alert_ = kFirstUnstoredAlert;
  std::deque<wire::ActivitySegment> recent_;
  std::atomic<uint64_t> dropped_{0};
  RelayOut relay_to_;
  // Relayed alerts, open and acknowledged, by this room's ids for them
  // (from kFirstRelayedAlert), and the ids by where they were raised.
  struct RelayedAlertShown {
    AlertOrigin origin;
    wire::Envelope shown;  // with this room's id
  };
  std::map<uint64_t, RelayedAlertShown> relayed_alerts_;
  std::map<std::pair<std::string, uint64_t>, uint64_t> relayed_ids_;
  static constexpr uint64_t kFirstRelayedAlert = uint64_t{1} << 63;
  uint64_t next_relayed_alert_ = kFirstRelayedAlert;
  std::optional<wire::Envelope> relayed_status_;
  double relayed_status_s_ = 0;  // SteadySeconds() when it came
};

}  // namespace posewatch
