#pragma once
// A client's connection to the server that comes back by itself: resolves,
// connects, says hello and, once welcomed, sends heartbeats; when the link
// drops it waits (back-off doubling up to a cap) and connects again, to the
// next of its servers, unless its owner says to stay down. The capture node's uplink and the
// viewer's link are both one of these plus what they do with the messages. Runs on the caller's
// io_context; every handler is called on its thread.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "proto/framed_socket.h"
#include "proto/tls_config.h"

namespace posewatch {

// A server a client may connect to, and how it is verified.
struct ServerAddress {
  HostPort address;
  std::shared_ptr<asio::ssl::context> tls;  // null: plaintext (loopback only, see tls_config.h)
  std::string text() const { return address.host + ":" + address.port; }
};

// Each of TEXTS (HOST:PORT), verified as TLS says; an error names the one at fault.
Result<std::vector<ServerAddress>> ParseServers(const std::vector<std::string>& texts,
                                                const ClientTlsOptions& tls);

struct ClientOptions {
  // Tried in turn, from the first: a link that cannot be made, or drops,
  // goes on to the next (a cluster's edges, docs/cluster.md).
  std::vector<ServerAddress> servers;
  double heartbeat_seconds = 1.0;
  double dead_after_seconds = 0;  // welcomed, nothing heard for this long: reconnect (0: never)
  double max_backoff_seconds = 4.0;
  // A connection not welcomed within this long is given up (a blackholed
  // link, a stalled TLS handshake): TCP alone may not notice. Once
  // welcomed, dead_after_seconds watches it.
  double connect_timeout_seconds = 10.0;
};

class ClientConnection {
 public:
  // The hello for each new connection.
  using HelloMaker = std::function<wire::Envelope()>;
  // The link is down for WHY; return true to connect again in RETRY_IN
  // seconds, false to stay down (the server refused, the work is done).
  using DownHandler = std::function<bool(const std::string& why, double retry_in)>;

  ClientConnection(asio::io_context& io, ClientOptions options, HelloMaker hello,
                   FramedSocket::MessageHandler on_message, DownHandler on_down);
  ~ClientConnection();

  void Start();
  // No more connections: timers cancelled, the open one closed.
  void Stop(const std::string& why);
  // The server accepted the hello: the back-off starts over, heartbeats and
  // the dead-server check begin.
  void Welcomed();
  // Closes the connection for WHY and goes down (ON_DOWN decides the retry).
  void Drop(const std::string& why);
  // The server is busy for a moment (another owns the session until its
  // lease runs out): the next try comes within half a second, not after
  // the back-off's cap.
  void RetrySoon();

  // The open connection, or null.
  FramedSocket* socket() const { return socket_ && socket_->open() ? socket_.get() : nullptr; }
  // The server connected to, or tried next.
  const ServerAddress& server() const { return options_.servers[current_]; }
  int connections() const { return connections_; }

 private:
  void Connect();
  void Down(const std::string& why);
  void Beat();

  asio::io_context& io_;
  ClientOptions options_;
  HelloMaker hello_;
  FramedSocket::MessageHandler on_message_;
  DownHandler on_down_;
  asio::steady_timer retry_timer_, heartbeat_timer_;
  asio::ip::tcp::resolver resolver_;
  std::shared_ptr<FramedSocket> socket_;
  double backoff_;
  bool welcomed_ = false;
  bool stopped_ = false;
  int64_t heard_us_ = 0;
  int connections_ = 0;
  size_t current_ = 0;  // of options_.servers
  // Handlers still queued on the io_context when this is gone do nothing.
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace posewatch
