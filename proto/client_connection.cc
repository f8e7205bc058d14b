#include "proto/client_connection.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "proto/wire_convert.h"

namespace posewatch {
namespace {

constexpr double kFirstBackoffSeconds = 0.25;
constexpr size_t kMaxQueued = 64;

std::chrono::microseconds Seconds(double s) {
  return std::chrono::microseconds(static_cast<int64_t>(s * 1e6));
}

}  // namespace

Result<std::vector<ServerAddress>> ParseServers(const std::vector<std::string>& texts,
                                                const ClientTlsOptions& tls) {
  if (texts.empty()) return Error{"--server: no server given"};
  std::vector<ServerAddress> servers;
  for (const std::string& text : texts) {
    Result<HostPort> hp = ParseHostPort(text);
    if (!hp) return Error{"--server '" + text + "': " + hp.error().message};
    Result<std::shared_ptr<asio::ssl::context>> context = ClientTlsContext(tls, *hp);
    if (!context) return Error{"--server '" + text + "': " + context.error().message};
    servers.push_back({*hp, *context});
  }
  return servers;
}

ClientConnection::ClientConnection(asio::io_context& io, ClientOptions options, HelloMaker hello,
                                   FramedSocket::MessageHandler on_message, DownHandler on_down)
    : io_(io),
      options_(std::move(options)),
      hello_(std::move(hello)),
      on_message_(std::move(on_message)),
      on_down_(std::move(on_down)),
      retry_timer_(io),
      heartbeat_timer_(io),
      resolver_(io),
      backoff_(kFirstBackoffSeconds) {}

ClientConnection::~ClientConnection() {
  *alive_ = false;
  if (socket_) socket_->Close("client stopping");
}

void ClientConnection::Start() {
  if (options_.servers.empty()) {
    stopped_ = true;
    on_down_("no server to connect to", 0);
    return;
  }
  Connect();
  Beat();
}

void ClientConnection::Stop(const std::string& why) {
  stopped_ = true;
  retry_timer_.cancel();
  heartbeat_timer_.cancel();
  resolver_.cancel();
  if (socket_) {
    auto s = std::move(socket_);
    s->Close(why);
  }
}

void ClientConnection::Welcomed() {
  welcomed_ = true;
  backoff_ = kFirstBackoffSeconds;
}

void ClientConnection::Drop(const std::string& why) {
  Down(why);
}

void ClientConnection::RetrySoon() {
  backoff_ = std::min(backoff_, 0.5);
}

void ClientConnection::Connect() {
  const ServerAddress& to = server();
  resolver_.async_resolve(
      to.address.host, to.address.port,
      [this, alive = alive_](std::error_code ec, asio::ip::tcp::resolver::results_type results) {
        if (!*alive || stopped_) return;
        if (ec) return Down("cannot resolve " + server().address.host + ": " + ec.message());
        auto socket = std::make_shared<asio::ip::tcp::socket>(io_);
        asio::async_connect(
            *socket, results,
            [this, alive, socket](std::error_code ec, const asio::ip::tcp::endpoint&) {
              if (!*alive || stopped_) return;
              if (ec) return Down("cannot connect to " + server().text() + ": " + ec.message());
              const ServerAddress& to = server();
              std::unique_ptr<ByteStream> stream =
                  to.tls ? TlsStream(std::move(*socket), to.tls, asio::ssl::stream_base::client,
                                     to.address.host)
                         : PlainStream(std::move(*socket));
              socket_ = std::make_shared<FramedSocket>(std::move(stream), kMaxQueued);
              ++connections_;
              heard_us_ = WallClockMicros();
              FramedSocket* s = socket_.get();
              socket_->Start(
                  [this](const wire::Envelope& m) {
                    heard_us_ = WallClockMicros();
                    on_message_(m);
                  },
                  [this, alive, s](const std::string& why) {
                    if (*alive && socket_.get() == s) Down("link lost: " + why);
                  });
              socket_->Send(hello_());
            });
      });
}

void ClientConnection::Down(const std::string& why) {
  if (stopped_) return;
  welcomed_ = false;
  if (socket_) {
    auto s = std::move(socket_);  // moved first: its close handler sees it is not current
    s->Close(why);
  }
  if (!on_down_(why, backoff_)) return;
  current_ = (current_ + 1) % options_.servers.size();
  retry_timer_.expires_after(Seconds(backoff_));
  // Doubled once every server has been tried: a dead one does not slow the way to the next.
  if (current_ == 0) backoff_ = std::min(backoff_ * 2, options_.max_backoff_seconds);
  retry_timer_.async_wait([this, alive = alive_](std::error_code ec) {
    if (!ec && *alive && !stopped_) Connect();
  });
}

void ClientConnection::Beat() {
  heartbeat_timer_.expires_after(Seconds(options_.heartbeat_seconds));
  heartbeat_timer_.async_wait([this, alive = alive_](std::error_code ec) {
    if (ec || !*alive || stopped_) return;
    if (FramedSocket* s = socket(); s != nullptr && !welcomed_) {
      if ((WallClockMicros() - heard_us_) * 1e-6 > options_.connect_timeout_seconds) {
        Down("no answer from the server within " +
             std::to_string(static_cast<int>(options_.connect_timeout_seconds)) + " s");
      }
    } else if (s != nullptr && welcomed_) {
      const double silent = (WallClockMicros() - heard_us_) * 1e-6;
      if (options_.dead_after_seconds > 0 && silent > options_.dead_after_seconds) {
        char why[64];
        std::snprintf(why, sizeof why, "no word from the server for %.1f s",
                      options_.dead_after_seconds);
        Down(why);
      } else {
        wire::Envelope hb;
        hb.mutable_heartbeat()->set_time_us(WallClockMicros());
        s->Send(hb);
      }
    }
    Beat();
  });
}

}  // namespace posewatch
