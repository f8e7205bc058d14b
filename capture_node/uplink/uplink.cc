#include "capture_node/uplink/uplink.h"

#include "proto/wire_convert.h"

namespace posewatch {
namespace {

constexpr size_t kMaxQueuedBatches = 16;  // well inside the link's send queue

}  // namespace

Uplink::Uplink(asio::io_context& io, UplinkOptions options, Spool* spool, Logger log)
    : options_(std::move(options)),
      spool_(spool),
      log_(std::move(log)),
      link_(
          io,
          {options_.servers, options_.heartbeat_seconds, options_.dead_after_seconds,
           options_.max_backoff_seconds},
          [this] { return Hello(); }, [this](const wire::Envelope& m) { OnMessage(m); },
          [this](const std::string& why, double retry_in) { return OnDown(why, retry_in); }) {}

void Uplink::Start() {
  link_.Start();
}

SiteMask HelloSites(const SiteMask& worn, const std::deque<wire::SensorSample>& pending) {
  SiteMask sites = worn;
  if (sites.none()) return sites;
  for (const wire::SensorSample& s : pending) {
    if (s.site() < static_cast<uint32_t>(kSensorSiteCount)) sites.set(s.site());
  }
  return sites;
}

wire::Envelope Uplink::Hello() const {
  wire::Envelope hello;
  wire::Hello* h = hello.mutable_hello();
  h->set_protocol_version(kProtocolVersion);
  h->set_role(wire::ROLE_CAPTURE);
  h->set_session_id(options_.session);
  h->set_token(options_.token);
  h->set_client_name(options_.client_name);
  h->set_run_id(spool_->run_id());
  const SiteMask sites = HelloSites(options_.sites, spool_->pending());
  for (int site = 0; site < kSensorSiteCount; ++site) {
    if (sites[site]) h->add_sites(static_cast<uint32_t>(site));
  }
  return hello;
}

bool Uplink::OnDown(const std::string& why, double retry_in) {
  welcomed_ = false;
  sent_ = 0;
  end_sent_ = false;
  if (refused_ || done_) return false;
  log_(why + "; " + std::to_string(spool_->pending().size()) +
       " samples kept in the spool; retrying in " + std::to_string(retry_in).substr(0, 4) + " s");
  return true;
}

void Uplink::OnMessage(const wire::Envelope& m) {
  switch (m.body_case()) {
    case wire::Envelope::kWelcome: {
      if (Result<std::string> rebased = spool_->Rebase(m.welcome().received()); !rebased) {
        // Nothing is sent that is not on disk: again on the next connection.
        link_.Drop(rebased.error().message);
        break;
      } else if (!rebased->empty()) {
        log_("warning: " + *rebased);
      }
      welcomed_ = true;
      sent_ = 0;  // counts what this connection carried: nothing yet
      link_.Welcomed();
      // What the welcome says is held (after Rebase, only numbers this node
      // sent) is not dropped but sent again, and acknowledged as a resend:
      // the server compares each with what it stored, so samples another
      // device sent under these numbers are found out (ERROR_CONFLICT)
      // instead of taking the place of these.
      log_("connected to " + link_.server().text() + ", session " + options_.session + ", " +
           std::to_string(spool_->pending().size()) + " samples to send");
      Pump();
      break;
    }
    case wire::Envelope::kAck: {
      if (Status held = spool_->CheckHeld(m.ack().received()); !held) return Refused(held);
      Result<size_t> dropped = spool_->Acknowledge(m.ack().received());
      if (!dropped) {
        log_(dropped.error().message);
        break;
      }
      sent_ -= std::min(sent_, *dropped);
      if (m.ack().end_of_take() && spool_->pending().empty()) {
        done_ = true;
        if (Status s = spool_->SaveState(); !s) log_(s.error().message);
      }
      Pump();
      break;
    }
    case wire::Envelope::kError:
      if (m.error().code() == wire::ERROR_SHUTTING_DOWN) {
        link_.Drop("server shutting down");
      } else if (m.error().code() == wire::ERROR_STORAGE || m.error().code() == wire::ERROR_BUSY ||
                 m.error().code() == wire::ERROR_TOO_MANY) {
        // The server cannot take the samples now: they stay in the spool.
        // Busy is for a moment (a lease running out, a link being replaced).
        if (m.error().code() == wire::ERROR_BUSY) link_.RetrySoon();
        link_.Drop(m.error().message());  // OnDown says what the spool keeps
      } else {
        Refused(Error{"server refused the capture node: " + m.error().message()});
      }
      break;
    default:
      break;  // heartbeats
  }
}

void Uplink::Refused(const Status& why) {
  refused_ = why.error().message;
  log_(*refused_ + " (" + std::to_string(spool_->pending().size()) + " samples kept in the spool)");
  link_.Drop("refused");
}

void Uplink::Notify() {
  Pump();
}

void Uplink::FinishTake() {
  finishing_ = true;
  Pump();
}

void Uplink::Pump() {
  FramedSocket* socket = link_.socket();
  if (!welcomed_ || socket == nullptr || done_) return;
  const auto& pending = spool_->pending();
  // Bounded by what is unacknowledged and by the socket's own queue.
  while (sent_ < pending.size() && sent_ < options_.samples_in_flight &&
         socket->queued() < kMaxQueuedBatches) {
    wire::Envelope e;
    wire::SampleBatch* b = e.mutable_samples();
    const size_t n = std::min(options_.batch_samples, pending.size() - sent_);
    for (size_t i = 0; i < n; ++i) *b->add_samples() = pending[sent_ + i];
    b->set_sent_time_us(WallClockMicros());
    socket->Send(e);
    // A send that fails closes the link, and its handler starts over: stop.
    if (link_.socket() != socket) return;
    sent_ += n;
  }
  if (finishing_ && !end_sent_ && sent_ == pending.size()) {
    wire::Envelope e;
    e.mutable_samples()->set_end_of_take(true);
    e.mutable_samples()->set_sent_time_us(WallClockMicros());
    socket->Send(e);
    end_sent_ = true;
  }
}

}  // namespace posewatch
