#pragma once
// posewatch-server's network side: accepts capture nodes and viewers on one
// TCP port, checks each hello (protocol version, role, session, credential)
// and hands the connection to its session. Anything wrong gets an Error message
// and a closed connection; nothing else is disturbed.

#include <future>
#include <map>
#include <memory>
#include <vector>

#include "common/util/rate_limit.h"
#include "proto/framed_socket.h"
#include "proto/tls_config.h"
#include "server/net/credential_counts.h"
#include "server/net/credentials.h"
#include "server/net/replay_stream.h"
#include "server/net/session_owners.h"
#include "server/session/session.h"

namespace posewatch {

struct ServerOptions {
  HostPort listen{"127.0.0.1", "7420"};
  // TLS on every connection (proto/tls_config.h); null: plaintext, which
  // Start() allows on a loopback address only.
  std::shared_ptr<asio::ssl::context> tls;
  SessionOptions session;
  double hello_timeout_seconds = 5;
  double idle_timeout_seconds = 15;  // a peer silent this long is dropped
  size_t viewer_queue = 64;          // poses a slow viewer may fall behind
  // Before a hello nothing is known of a peer, so it gets little: a few
  // connections per address, a few hundred in all, and a small first frame.
  size_t max_unauthenticated = 256;
  size_t max_unauthenticated_per_address = 16;
  size_t hello_max_bytes = 4096;
  double accept_backoff_seconds = 0.1;  // after a failed accept (out of file descriptors)
  int reconstruction_threads = 0;       // every session's; 0: one per usable core
  // Patients whose capture node may be connected at once (0: any number).
  // One more is refused ERROR_BUSY, so in a cluster it goes on to another
  // server rather than slowing every patient here behind real time.
  size_t max_patients = 0;
  // A patient whose link dropped keeps its place this long, with its take
  // open: longer than its lease is kept here (SessionLeases) and its node's back-off.
  double patient_place_seconds = 30;
  // Session -> HOST[:PORT]: its poses also go to an avatar tool over VMC.
  std::map<std::string, std::string> vmc;
  // In a cluster, which server owns a session's capture node (none: this
  // one, always). Outlives the server.
  SessionOwners* owners = nullptr;
  // In a cluster, the connections each credential holds at the other
  // servers (none: this server's are all). Outlives the server.
  CredentialCounts* credential_counts = nullptr;
};

class ReconstructionServer {
 public:
  using Logger = std::function<void(const std::string&)>;
  // DBS: the databases of the sets of remotes patients wear; it outlives the server.
  ReconstructionServer(asio::io_context& io, DatabaseSets& dbs, Credentials credentials,
                       ServerOptions options, Logger log);
  ~ReconstructionServer();

  Status Start();
  // New credentials (SIGHUP): connections whose credential is gone, revoked
  // or no longer covers their session are closed; everyone else stays.
  void Reload(Credentials credentials);
  uint16_t port() const;
  // Stops accepting, ends every session's take (written to disk), closes all.
  void Stop();
  std::vector<std::pair<std::string, SessionCounters>> counters() const;

 private:
  struct Peer {
    std::shared_ptr<FramedSocket> socket;
    std::string address;         // the remote IP, for the per-address limit
    bool authenticated = false;  // said a good hello
    Session* session = nullptr;
    wire::Role role = wire::ROLE_UNSPECIFIED;
    std::string credential;  // its id
    std::string name;        // the person or device, for the record
    bool clinic = false;     // may acknowledge and close alerts
    int64_t heard_us = 0;
    int64_t since_us = 0;
    std::shared_ptr<ReplayStream> replay;  // a viewer watching a recording
    bool replay_opening = false;           // the recording is being opened for it
    wire::ReplayRequest replay_request;    // what it asked last, applied once opened
    double welcomed_s = 0;                 // its good hello (SteadySeconds)
  };
  void Accept();
  // A connection that has not said hello is one fewer.
  void Authenticated(Peer* peer);
  void OnMessage(Peer* peer, const wire::Envelope& m);
  void OnHello(Peer* peer, const wire::Hello& hello);
  void Refuse(Peer* peer, wire::ErrorCode code, const std::string& message);
  void Tick();
  // This server's open connections per credential.
  std::map<std::string, uint32_t> OpenByCredential() const;
  // Tells the other servers this server's connections per credential, and
  // closes the newest of a credential that holds more than it may over the
  // cluster: connections made at several servers at once, before either
  // had heard of the other's, and, once it has held more for
  // kOverLimitSeconds, any (a NATS partition healed: each side let its own in).
  void ShareCredentialCounts();
  wire::Envelope History(const std::string& patient);
  // Whether PEER's credential has asked the history (a reply, a recording
  // to replay) more than a few times at once, or more than once a second
  // since, on any of its connections: each query reads it on the io thread,
  // so a viewer asking in a loop, or reconnecting to ask again, would hold
  // up every patient's poses.
  bool AskedTooSoon(Peer* peer);
  // A recording for PEER to watch: its file is opened (indexed: an hour's
  // is read through) on a thread of its own, then played from this one.
  void Replay(Peer* peer, const wire::ReplayRequest& request);
  void Opened(const std::weak_ptr<FramedSocket>& socket, int64_t recording,
              Result<BvhFrameReader> frames);

  asio::io_context& io_;
  DatabaseSets& dbs_;
  const MotionDatabase& db_;  // the default set's
  Credentials credentials_;
  ServerOptions options_;
  Logger log_;
  asio::ip::tcp::acceptor acceptor_;
  asio::steady_timer timer_;
  asio::steady_timer accept_backoff_;
  size_t unauthenticated_ = 0;
  std::map<std::string, size_t> unauthenticated_by_address_;
  std::map<FramedSocket*, std::unique_ptr<Peer>> peers_;
  std::map<std::string, double> over_limit_since_;          // credential: SteadySeconds
  std::map<std::string, RateLimit> history_asks_;           // by credential
  std::vector<std::future<void>> opening_;                  // recordings being opened for replay
  std::shared_ptr<char> alive_ = std::make_shared<char>();  // for what they post back
  ReconstructionPool pool_;                                 // outlives the sessions
  std::map<std::string, std::unique_ptr<Session>> sessions_;
  bool stopped_ = false;
};

}  // namespace posewatch
