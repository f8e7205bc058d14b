#include "server/session/viewer_room.h"

#include <algorithm>
#include <vector>

#include "common/util/log_text.h"
#include "common/util/steady_seconds.h"
#include "proto/framing.h"
#include "proto/wire_convert.h"

namespace posewatch {
namespace {

constexpr size_t kAlertsOnJoin = 32;  // well inside a viewer's send queue
constexpr size_t kRecentActivities = 5;
// Relayed alerts kept for viewers that join: a flood from a server gone
// wrong cannot grow the room without bound.
constexpr size_t kRelayedAlerts = 1024;
// A relayed status older than this: the capture server stopped sending
// (it died, or the node left it), and the room's own status counts again.
constexpr double kRelayedStatusSeconds = 3;

}  // namespace

void AlertRowToWire(const AlertRow& a, wire::Alert* w) {
  w->set_id(static_cast<uint64_t>(a.id));
  w->set_kind(a.event.kind);
  w->set_severity(static_cast<wire::Severity>(a.event.severity));
  w->set_time(a.event.time);
  w->set_message(a.event.message);
  w->set_state(a.state == "closed"         ? wire::ALERT_CLOSED
               : a.state == "acknowledged" ? wire::ALERT_ACKNOWLEDGED
                                           : wire::ALERT_OPEN);
  w->set_acknowledged_by(a.acknowledged_by);
  w->set_raised_time_us(a.raised_us);
  w->set_acknowledged_time_us(a.acknowledged_us);
}

ViewerRoom::ViewerRoom(std::string session_id, wire::Envelope skeleton, HistoryStore* history,
                       Logger log)
    : id_(std::move(session_id)),
      skeleton_(std::move(skeleton)),
      history_(history),
      log_(std::move(log)) {
  // Alerts still open from before a restart are shown to viewers again.
  if (!history_) return;
  Result<std::vector<AlertRow>> open = history_->Alerts(id_, true);
  if (!open) {
    log_(open.error().message);
    return;
  }
  for (const AlertRow& a : *open) {
    wire::Envelope e;
    AlertRowToWire(a, e.mutable_alert());
    alerts_[e.alert().id()] = e;
  }
}

void ViewerRoom::Add(std::shared_ptr<FramedSocket> socket, bool may_acknowledge,
                     wire::Envelope* status) {
  wire::Envelope welcome;
  welcome.mutable_welcome()->set_protocol_version(kProtocolVersion);
  welcome.mutable_welcome()->set_session_id(id_);
  welcome.mutable_welcome()->set_server_name("posewatch-server");
  welcome.mutable_welcome()->set_may_acknowledge(may_acknowledge);
  socket->Send(welcome);
  socket->Send(skeleton_);
  // The newest open alerts (this server's, then the relayed ones), as many as
  // leave room in the viewer's queue (the rest are in the histories): a
  // flapping remote's warnings cannot shut viewers out.
  std::vector<const wire::Envelope*> open;
  for (const auto& [id, a] : alerts_) open.push_back(&a);
  for (const auto& [id, a] : relayed_alerts_) open.push_back(&a.shown);
  const size_t skip = open.size() > kAlertsOnJoin ? open.size() - kAlertsOnJoin : 0;
  for (size_t i = skip; i < open.size(); ++i) socket->Send(*open[i]);
  if (!socket->open()) return;
  FramedSocket* joined = socket.get();
  viewers_.insert(std::move(socket));
  SendStatus(status, joined);
}

void ViewerRoom::Remove(FramedSocket* socket) {
  for (auto it = viewers_.begin(); it != viewers_.end(); ++it) {
    if (it->get() == socket) {
      viewers_.erase(it);
      return;
    }
  }
}

void ViewerRoom::Broadcast(const wire::Envelope& message, bool droppable) {
  if (viewers_.empty() && !relay_to_) return;  // nobody to encode it for
  auto frame = std::make_shared<std::string>();
  if (Status s = AppendFrame(message, frame.get()); !s) return;
  if (relay_to_) relay_to_(message, std::string_view(*frame).substr(kFrameHeaderBytes));
  SendFrame(frame, droppable);
}

void ViewerRoom::ShowRelayed(const wire::Envelope& message, const std::string& from) {
  switch (message.body_case()) {
    case wire::Envelope::kPose:
      return Send(message, true);
    case wire::Envelope::kStatus:
      relayed_status_ = message;
      relayed_status_s_ = SteadySeconds();
      return Send(RelayedStatus(), false);
    case wire::Envelope::kAlert: {
      const wire::Alert& a = message.alert();
      const std::pair<std::string, uint64_t> origin(from, a.id());
      auto known = relayed_ids_.find(origin);
      // A change to an alert this room never showed: nothing its viewers know.
      if (known == relayed_ids_.end() && a.state() != wire::ALERT_OPEN) return;
      const uint64_t id = known != relayed_ids_.end() ? known->second : next_relayed_alert_++;
      wire::Envelope shown = message;
      shown.mutable_alert()->set_id(id);
      if (a.state() == wire::ALERT_CLOSED || a.severity() == wire::SEVERITY_INFO) {
        relayed_alerts_.erase(id);
        relayed_ids_.erase(origin);
      } else {
        relayed_alerts_[id] = {{from, a.id()}, shown};
        relayed_ids_[origin] = id;
        if (relayed_alerts_.size() > kRelayedAlerts) {
          const RelayedAlertShown& oldest = relayed_alerts_.begin()->second;
          relayed_ids_.erase({oldest.origin.server, oldest.origin.id});
          relayed_alerts_.erase(relayed_alerts_.begin());
        }
      }
      return Send(shown, false);
    }
    default:
      return;  // the relay carries nothing else
  }
}

void ViewerRoom::Tell(FramedSocket* viewer, const wire::Envelope& message) {
  auto it = std::find_if(viewers_.begin(), viewers_.end(),
                         [&](const std::shared_ptr<FramedSocket>& v) { return v.get() == viewer; });
  if (it != viewers_.end()) (*it)->Send(message);
}

std::optional<ViewerRoom::AlertOrigin> ViewerRoom::RelayedAlert(uint64_t id) const {
  auto it = relayed_alerts_.find(id);
  if (it == relayed_alerts_.end()) return std::nullopt;
  return it->second.origin;
}

void ViewerRoom::ForgetRelayed() {
  relayed_alerts_.clear();
  relayed_ids_.clear();
  relayed_status_.reset();
}

wire::Envelope ViewerRoom::RelayedStatus() const {
  wire::Envelope status = *relayed_status_;
  status.mutable_status()->set_viewers(static_cast<int>(viewers_.size()));
  return status;
}

bool ViewerRoom::relaying() const {
  return relayed_status_ && SteadySeconds() - relayed_status_s_ < kRelayedStatusSeconds;
}

void ViewerRoom::Send(const wire::Envelope& message, bool droppable) {
  if (viewers_.empty()) return;  // nobody to encode it for
  auto frame = std::make_shared<std::string>();
  if (Status s = AppendFrame(message, frame.get()); !s) return;
  SendFrame(frame, droppable);
}

void ViewerRoom::SendFrame(const std::shared_ptr<std::string>& frame, bool droppable) {
  uint64_t dropped = 0;
  // A copy: a viewer whose queue overflows is closed, and so removed, mid-loop.
  const std::vector<std::shared_ptr<FramedSocket>> viewers(viewers_.begin(), viewers_.end());
  for (const auto& v : viewers) {
    const uint64_t before = v->dropped();
    v->SendEncoded(frame, droppable);
    dropped += v->dropped() - before;
  }
  dropped_.fetch_add(dropped, std::memory_order_relaxed);
}

void ViewerRoom::RememberSegment(const ActivitySegment& seg) {
  wire::ActivitySegment w;
  w.set_label(seg.label);
  w.set_start(seg.start);
  w.set_end(seg.end);
  w.set_confidence(static_cast<float>(seg.confidence));
  w.set_steps(seg.steps);
  recent_.push_back(w);
  if (recent_.size() > kRecentActivities) recent_.pop_front();
}

void ViewerRoom::SendStatus(wire::Envelope* e, FramedSocket* only) {
  if (relaying()) {
    // The capture server's status is what viewers see, not this one's.
    if (only) only->Send(RelayedStatus());
    return;
  }
  wire::SessionStatus* s = e->mutable_status();
  s->set_viewers(static_cast<int>(viewers_.size()));
  for (const wire::ActivitySegment& seg : recent_) *s->add_recent_activities() = seg;
  if (only) {
    only->Send(*e);
  } else {
    Broadcast(*e, false);
  }
}

void ViewerRoom::Raise(const AlertEvent& event, int64_t recording_id) {
  const int64_t now = WallClockMicros();
  uint64_t id = next_unstored_alert_++;
  if (history_) {
    Result<int64_t> row = history_->AddAlert(recording_id, id_, event, now);
    if (!row) {
      log_(row.error().message);
    } else {
      id = static_cast<uint64_t>(*row);
    }
  }
  wire::Envelope e;
  wire::Alert* a = e.mutable_alert();
  a->set_id(id);
  a->set_kind(event.kind);
  a->set_severity(static_cast<wire::Severity>(event.severity));
  a->set_time(event.time);
  a->set_message(event.message);
  for (const auto& [key, value] : event.evidence) (*a->mutable_evidence())[key] = value;
  a->set_state(wire::ALERT_OPEN);
  a->set_raised_time_us(now);
  log_("alert " + event.kind + ": " + event.message);
  if (event.severity != AlertSeverity::kInfo) alerts_[id] = e;
  Broadcast(e, false);
}

Status ViewerRoom::Acknowledge(const wire::AlertAck& ack, const std::string& by) {
  auto it = alerts_.find(ack.id());
  if (it == alerts_.end()) return {};  // closed meanwhile, or never raised: nothing to do
  const int64_t now = WallClockMicros();
  // Stored first: nobody is shown an acknowledgement the history does not hold.
  if (history_) {
    Result<bool> r = history_->SetAlertState(static_cast<int64_t>(ack.id()),
                                             ack.close() ? "closed" : "acknowledged", by, now);
    // An alert the history never held (raised while it could not write) is
    // acknowledged here only; any other failure changes nothing.
    const bool unstored = ack.id() >= kFirstUnstoredAlert;
    if (!r || (!*r && !unstored)) {
      const std::string why = r ? "no such alert in the history" : r.error().message;
      log_(why);
      return Error{"the acknowledgement could not be stored: " + why};
    }
  }
  wire::Alert* a = it->second.mutable_alert();
  a->set_state(ack.close() ? wire::ALERT_CLOSED : wire::ALERT_ACKNOWLEDGED);
  a->set_acknowledged_by(by);
  a->set_acknowledged_time_us(now);
  log_("alert " + std::to_string(ack.id()) + " " + (ack.close() ? "closed" : "acknowledged") +
       " by " + LogText(by));
  const wire::Envelope update = it->second;
  if (ack.close()) alerts_.erase(it);
  Broadcast(update, false);
  return {};
}

}  // namespace posewatch
