#include "capture_node/uplink/uplink.h"

#include "proto/wire_convert.h"

namespace posewatch {

Uplink::Uplink(asio::io_context& io, UplinkOptions options, Spool* spool, Logger log)
    : io_(io),
      options_(std::move(options)),
      spool_(spool),
      log_(std::move(log)),
      retry_timer_(io),
      heartbeat_timer_(io),
      resolver_(io) {}

Uplink::~Uplink() {
  *alive_ = false;
  if (socket_) socket_->Close("capture node stopping");
}

void Uplink::Start() {
  Connect();
  Beat();
}

void Uplink::Connect() {
  welcomed_ = false;
  resolver_.async_resolve(
      options_.server.host, options_.server.port,
      [this, alive = alive_](std::error_code ec, asio::ip::tcp::resolver::results_type results) {
        if (!*alive) return;
        if (ec) return Retry("cannot resolve " + options_.server.host + ": " + ec.message());
        auto socket = std::make_shared<asio::ip::tcp::socket>(io_);
        asio::async_connect(
            *socket, results,
            [this, alive, socket](std::error_code ec, const asio::ip::tcp::endpoint&) {
              if (!*alive) return;
              if (ec) return Retry("cannot connect: " + ec.message());
              socket_ = std::make_shared<FramedSocket>(std::move(*socket), 64);
              ++connections_;
              heard_us_ = WallClockMicros();
              socket_->Start([this](const wire::Envelope& m) { OnMessage(m); },
                             [this, alive, s = socket_.get()](const std::string& why) {
                               if (!*alive || socket_.get() != s) return;
                               Retry("link lost: " + why);
                             });
              wire::Envelope hello;
              wire::Hello* h = hello.mutable_hello();
              h->set_protocol_version(kProtocolVersion);
              h->set_role(wire::ROLE_CAPTURE);
              h->set_session_id(options_.session);
              h->set_token(options_.token);
              h->set_client_name(options_.client_name);
              h->set_run_id(spool_->run_id());
              socket_->Send(hello);
            });
      });
}

void Uplink::Retry(const std::string& why) {
  if (refused_ || done_) return;
  log_(why + "; retrying in " + std::to_string(backoff_).substr(0, 4) + " s");
  if (socket_) {
    auto s = std::move(socket_);
    s->Close(why);
  }
  welcomed_ = false;
  sent_ = in_flight_ = 0;
  end_sent_ = false;
  retry_timer_.expires_after(std::chrono::microseconds(static_cast<int64_t>(backoff_ * 1e6)));
  backoff_ = std::min(backoff_ * 2, options_.max_backoff_seconds);
  retry_timer_.async_wait([this, alive = alive_](std::error_code ec) {
    if (!ec && *alive) Connect();
  });
}

void Uplink::OnMessage(const wire::Envelope& m) {
  heard_us_ = WallClockMicros();
  switch (m.body_case()) {
    case wire::Envelope::kWelcome: {
      welcomed_ = true;
      backoff_ = 0.25;
      Result<size_t> dropped = spool_->Acknowledge(m.welcome().received());
      if (!dropped) log_(dropped.error().message);
      log_("connected to " + options_.server.host + ":" + options_.server.port + ", session " +
           options_.session + ", " + std::to_string(spool_->pending().size()) + " samples to send");
      Pump();
      break;
    }
    case wire::Envelope::kAck: {
      Result<size_t> dropped = spool_->Acknowledge(m.ack().received());
      if (!dropped) {
        log_(dropped.error().message);
        break;
      }
      sent_ -= std::min(sent_, *dropped);
      if (in_flight_ > 0) --in_flight_;
      if (m.ack().end_of_take() && spool_->pending().empty()) {
        done_ = true;
        if (Status s = spool_->SaveState(); !s) log_(s.error().message);
      }
      Pump();
      break;
    }
    case wire::Envelope::kError:
      if (m.error().code() == wire::ERROR_SHUTTING_DOWN) {
        Retry("server shutting down");
      } else {
        refused_ = m.error().message();
        log_("server refused the capture node: " + *refused_);
        socket_->Close("refused");
      }
      break;
    default:
      break;  // heartbeats
  }
}

void Uplink::Notify() {
  Pump();
}

void Uplink::FinishTake() {
  finishing_ = true;
  Pump();
}

void Uplink::Pump() {
  if (!welcomed_ || !socket_ || !socket_->open() || done_) return;
  const auto& pending = spool_->pending();
  while (sent_ < pending.size() && in_flight_ < options_.batches_in_flight) {
    wire::Envelope e;
    wire::SampleBatch* b = e.mutable_samples();
    const size_t n = std::min(options_.batch_samples, pending.size() - sent_);
    for (size_t i = 0; i < n; ++i) *b->add_samples() = pending[sent_ + i];
    b->set_sent_time_us(WallClockMicros());
    socket_->Send(e);
    sent_ += n;
    ++in_flight_;
  }
  if (finishing_ && !end_sent_ && sent_ == pending.size()) {
    wire::Envelope e;
    e.mutable_samples()->set_end_of_take(true);
    e.mutable_samples()->set_sent_time_us(WallClockMicros());
    socket_->Send(e);
    end_sent_ = true;
    ++in_flight_;
  }
}

void Uplink::Beat() {
  heartbeat_timer_.expires_after(
      std::chrono::microseconds(static_cast<int64_t>(options_.heartbeat_seconds * 1e6)));
  heartbeat_timer_.async_wait([this, alive = alive_](std::error_code ec) {
    if (ec || !*alive) return;
    if (socket_ && socket_->open() && welcomed_) {
      if ((WallClockMicros() - heard_us_) * 1e-6 > options_.dead_after_seconds) {
        Retry("no word from the server for " + std::to_string(int(options_.dead_after_seconds)) +
              " s");
      } else {
        wire::Envelope hb;
        hb.mutable_heartbeat()->set_time_us(WallClockMicros());
        socket_->Send(hb);
      }
    }
    Beat();
  });
}

}  // namespace posewatch
