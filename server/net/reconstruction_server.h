#pragma once
// posewatch-server's network side: accepts capture nodes and viewers on one
// TCP port, checks each hello (protocol version, role, session, token) and
// hands the connection to its session. Anything wrong gets an Error message
// and a closed connection; nothing else is disturbed.

#include <map>
#include <memory>

#include "proto/framed_socket.h"
#include "server/net/access_tokens.h"
#include "server/net/replay_stream.h"
#include "server/session/session.h"

namespace posewatch {

struct ServerOptions {
  HostPort listen{"127.0.0.1", "7420"};
  SessionOptions session;
  double hello_timeout_seconds = 5;
  double idle_timeout_seconds = 15;  // a peer silent this long is dropped
  size_t viewer_queue = 64;          // poses a slow viewer may fall behind
};

class ReconstructionServer {
 public:
  using Logger = std::function<void(const std::string&)>;
  ReconstructionServer(asio::io_context& io, const MotionDatabase& db, AccessTokens tokens,
                       ServerOptions options, Logger log);
  ~ReconstructionServer();

  Status Start();
  uint16_t port() const;
  // Stops accepting, ends every session's take (written to disk), closes all.
  void Stop();
  std::vector<std::pair<std::string, SessionCounters>> counters() const;

 private:
  struct Peer {
    std::shared_ptr<FramedSocket> socket;
    Session* session = nullptr;
    wire::Role role = wire::ROLE_UNSPECIFIED;
    int64_t heard_us = 0;
    int64_t since_us = 0;
    std::shared_ptr<ReplayStream> replay;  // a viewer watching a recording
  };
  void Accept();
  void OnMessage(Peer* peer, const wire::Envelope& m);
  void OnHello(Peer* peer, const wire::Hello& hello);
  void Refuse(Peer* peer, wire::ErrorCode code, const std::string& message);
  void Tick();
  wire::Envelope History(const std::string& patient);
  void Replay(Peer* peer, const wire::ReplayRequest& request);

  asio::io_context& io_;
  const MotionDatabase& db_;
  AccessTokens tokens_;
  ServerOptions options_;
  Logger log_;
  asio::ip::tcp::acceptor acceptor_;
  asio::steady_timer timer_;
  std::map<FramedSocket*, std::unique_ptr<Peer>> peers_;
  std::map<std::string, std::unique_ptr<Session>> sessions_;
  bool stopped_ = false;
};

}  // namespace posewatch
