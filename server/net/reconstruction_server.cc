#include "server/net/reconstruction_server.h"

#include <algorithm>
#include <semaphore>
#include <span>
#include <vector>

#include "common/util/log_text.h"
#include "common/util/steady_seconds.h"
#include "proto/vmc/vmc_sender.h"

namespace posewatch {
namespace {

constexpr size_t kMaxClientName = 128;  // client names, for the log
// A history reply's rows (each well under 1 KiB): far inside a frame.
constexpr size_t kHistoryRecordings = 300, kHistoryDays = 400, kHistoryAlerts = 300;
// What one credential may hold open at once (a family's few screens), and
// replays per session (each holds its recording's file open, and an index of it).
constexpr size_t kConnectionsPerCredential = 16, kReplaysPerSession = 4;
// History queries (replies, replays) a credential may make at once; then
// one a second: a person looks at the history, then opens a recording.
constexpr double kHistoryBurst = 4;
// A credential above its limit over the cluster this long is cut back
// whatever its connections' age: longer than a dead server's connections
// are counted, and than the others take to say theirs.
constexpr double kOverLimitSeconds = CredentialCounts::kForgetSeconds + 2;

// A connection that counts against its credential's limit: not on its way
// out (a viewer that stops reading stays open until its last message is written).
bool Counts(const std::shared_ptr<FramedSocket>& socket) {
  return socket->open() && !socket->closing();
}

}  // namespace

ReconstructionServer::ReconstructionServer(asio::io_context& io, DatabaseSets& dbs,
                                           Credentials credentials, ServerOptions options,
                                           Logger log)
    : io_(io),
      dbs_(dbs),
      db_(dbs.default_db()),
      credentials_(std::move(credentials)),
      options_(std::move(options)),
      log_(std::move(log)),
      acceptor_(io),
      timer_(io),
      accept_backoff_(io),
      pool_(options_.reconstruction_threads) {
  options_.session.pool = &pool_;
}

ReconstructionServer::~ReconstructionServer() {
  Stop();
  alive_.reset();
  for (std::future<void>& f : opening_) f.wait();
}

Status ReconstructionServer::Start() {
  // Every session reconstructs with these: refused now, not found out per
  // session while samples are acknowledged and no pose comes.
  if (Result<std::unique_ptr<Reconstructor>> probe =
          Reconstructor::Create(db_, options_.session.reconstructor);
      !probe) {
    return Error{"reconstruction options: " + probe.error().message};
  }
  // Resolved once, here, not on the io thread when the session starts; an
  // avatar screen that cannot be found is no reason to leave patients unwatched.
  for (auto it = options_.vmc.begin(); it != options_.vmc.end();) {
    Result<std::string> numeric = VmcSender::Resolve(it->second);
    if (numeric) {
      it->second = *numeric;
      ++it;
    } else {
      log_("--vmc " + it->first + ": " + numeric.error().message + "; that session sends no VMC");
      it = options_.vmc.erase(it);
    }
  }
  if (!options_.tls && !IsLoopback(options_.listen.host)) {
    return Error{"plaintext is for loopback only: " + options_.listen.host +
                 " needs a TLS certificate and key"};
  }
  std::error_code ec;
  asio::ip::tcp::resolver resolver(io_);
  auto endpoints = resolver.resolve(options_.listen.host, options_.listen.port, ec);
  if (ec || endpoints.empty()) {
    return Error{"cannot resolve " + options_.listen.host + ": " + ec.message()};
  }
  const asio::ip::tcp::endpoint endpoint = *endpoints.begin();
  acceptor_.open(endpoint.protocol(), ec);
  if (!ec) acceptor_.set_option(asio::ip::tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor_.bind(endpoint, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    return Error{"cannot listen on " + options_.listen.host + ":" + options_.listen.port + ": " +
                 ec.message()};
  }
  Accept();
  Tick();
  return {};
}

uint16_t ReconstructionServer::port() const {
  std::error_code ec;
  return acceptor_.local_endpoint(ec).port();
}

void ReconstructionServer::Accept() {
  acceptor_.async_accept([this](std::error_code ec, asio::ip::tcp::socket socket) {
    if (stopped_) return;
    if (ec) {
      // Out of file descriptors (or another transient failure): wait, instead
      // of spinning on an accept that fails at once.
      log_("accept failed: " + ec.message());
      accept_backoff_.expires_after(
          std::chrono::microseconds(static_cast<int64_t>(options_.accept_backoff_seconds * 1e6)));
      accept_backoff_.async_wait([this](std::error_code e) {
        if (!e && !stopped_) Accept();
      });
      return;
    }
    auto peer = std::make_unique<Peer>();
    std::error_code ep;
    peer->address = socket.remote_endpoint(ep).address().to_string();
    std::unique_ptr<ByteStream> stream =
        options_.tls ? TlsStream(std::move(socket), options_.tls, asio::ssl::stream_base::server)
                     : PlainStream(std::move(socket));
    peer->socket = std::make_shared<FramedSocket>(std::move(stream), options_.viewer_queue);
    peer->socket->set_max_frame(options_.hello_max_bytes);
    peer->heard_us = peer->since_us = WallClockMicros();
    Peer* p = peer.get();
    FramedSocket* key = p->socket.get();
    peers_[key] = std::move(peer);
    ++unauthenticated_;
    ++unauthenticated_by_address_[p->address];
    p->socket->Start([this, p](const wire::Envelope& m) { OnMessage(p, m); },
                     [this, key](const std::string& why) {
                       auto it = peers_.find(key);
                       if (it == peers_.end()) return;
                       Peer* peer = it->second.get();
                       if (peer->replay) peer->replay->Stop();
                       if (peer->session) {
                         if (peer->role == wire::ROLE_CAPTURE) peer->session->DetachCapture(key);
                         if (peer->role == wire::ROLE_VIEWER) peer->session->RemoveViewer(key);
                       }
                       Authenticated(peer);
                       log_(key->peer() + " closed: " + LogText(why, 200));
                       // Erased later: this runs inside the socket's own handler.
                       asio::post(io_, [this, key] { peers_.erase(key); });
                     });
    if (unauthenticated_ > options_.max_unauthenticated ||
        unauthenticated_by_address_[p->address] > options_.max_unauthenticated_per_address) {
      Refuse(p, wire::ERROR_TOO_MANY, "too many connections waiting to say hello");
    }
    Accept();
  });
}

void ReconstructionServer::Authenticated(Peer* peer) {
  if (peer->authenticated) return;
  peer->authenticated = true;
  peer->welcomed_s = SteadySeconds();
  --unauthenticated_;
  auto it = unauthenticated_by_address_.find(peer->address);
  if (it != unauthenticated_by_address_.end() && --it->second == 0) {
    unauthenticated_by_address_.erase(it);
  }
}

void ReconstructionServer::Refuse(Peer* peer, wire::ErrorCode code, const std::string& message) {
  wire::Envelope e;
  e.mutable_error()->set_code(code);
  e.mutable_error()->set_message(message);
  log_(peer->socket->peer() + " refused: " + LogText(message, 200));
  peer->socket->CloseWith(&e, message);
}

void ReconstructionServer::OnHello(Peer* peer, const wire::Hello& h) {
  if (h.protocol_version() != kProtocolVersion) {
    return Refuse(peer, wire::ERROR_BAD_VERSION,
                  "protocol version " + std::to_string(h.protocol_version()) +
                      " is not supported (this server speaks " + std::to_string(kProtocolVersion) +
                      ")");
  }
  if (h.role() != wire::ROLE_CAPTURE && h.role() != wire::ROLE_VIEWER) {
    return Refuse(peer, wire::ERROR_BAD_ROLE, "unknown role " + std::to_string(h.role()));
  }
  if (!IsIdentifier(h.session_id())) {
    return Refuse(peer, wire::ERROR_MALFORMED,
                  "hello: session_id must be 1-64 letters, digits, '.', '_' or '-'");
  }
  if (h.client_name().size() > kMaxClientName) {
    return Refuse(peer, wire::ERROR_MALFORMED,
                  "hello: client_name longer than " + std::to_string(kMaxClientName) + " bytes");
  }
  SiteMask worn;
  for (uint32_t site : h.sites()) {
    if (site >= static_cast<uint32_t>(kSensorSiteCount)) {
      return Refuse(peer, wire::ERROR_MALFORMED,
                    "hello: site " + std::to_string(site) + " out of range (0-" +
                        std::to_string(kSensorSiteCount - 1) + ")");
    }
    if (worn[site]) {
      return Refuse(peer, wire::ERROR_MALFORMED,
                    "hello: site " + std::string(SiteName(SensorSite(site))) + " listed twice");
    }
    worn.set(site);
  }
  // Every way a credential can fail looks the same to the peer, so neither
  // sessions nor credentials can be probed; the log says which it was.
  Result<const Credential*> who = credentials_.Authenticate(h.token(), h.session_id(), h.role());
  if (!who) {
    log_(peer->socket->peer() + ": " + who.error().message);
    return Refuse(peer, wire::ERROR_BAD_TOKEN, "session or token not accepted");
  }
  // Counted over the cluster: an attacker with one credential does not get
  // the limit at every server.
  const auto open =
      static_cast<uint32_t>(std::count_if(peers_.begin(), peers_.end(), [&](const auto& p) {
        return p.second->session && p.second->credential == (*who)->id && Counts(p.second->socket);
      }));
  const uint32_t elsewhere =
      options_.credential_counts ? options_.credential_counts->Elsewhere((*who)->id) : 0;
  if (open + elsewhere >= kConnectionsPerCredential) {
    return Refuse(peer, wire::ERROR_TOO_MANY,
                  "this credential has " + std::to_string(open + elsewhere) +
                      " connections open already" +
                      (elsewhere ? " (" + std::to_string(elsewhere) + " at other servers)" : ""));
  }
  // Before the lease: a server that is full must not take one. A patient
  // whose link just dropped keeps its place for longer than its lease is
  // kept here, so that another cannot take it before the node is back.
  if (h.role() == wire::ROLE_CAPTURE && options_.max_patients > 0) {
    const size_t others =
        static_cast<size_t>(std::count_if(sessions_.begin(), sessions_.end(), [&](const auto& s) {
          return s.first != h.session_id() &&
                 (s.second->capture_connected() ||
                  s.second->CaptureWithin(options_.patient_place_seconds));
        }));
    if (others >= options_.max_patients) {
      log_(peer->socket->peer() + ": capture node for session " + h.session_id() +
           " refused: this server has its " + std::to_string(others) + " patients");
      return Refuse(peer, wire::ERROR_BUSY,
                    "this server reconstructs as many patients as it may (" +
                        std::to_string(options_.max_patients) + "); try another server");
    }
  }
  // In a cluster one server at a time owns a patient's capture node; the
  // node is refused (and comes back, or goes on to the owner) until this one does.
  if (h.role() == wire::ROLE_CAPTURE && options_.owners &&
      !options_.owners->Holds(h.session_id())) {
    const std::string owner = options_.owners->Owner(h.session_id());
    // What was read of its run may lack what the owner stores meanwhile.
    if (auto it = sessions_.find(h.session_id()); it != sessions_.end())
      it->second->ForgetReadBack();
    log_(peer->socket->peer() + ": session " + h.session_id() + " is owned by " +
         (owner.empty() ? "another server, or its lease is being taken" : LogText(owner)));
    return Refuse(peer, wire::ERROR_BUSY,
                  "session " + h.session_id() + " is owned by another server for now");
  }
  std::unique_ptr<Session>& session = sessions_[h.session_id()];
  if (!session) {
    SessionOptions so = options_.session;
    if (auto vmc = options_.vmc.find(h.session_id()); vmc != options_.vmc.end())
      so.vmc = vmc->second;
    session = std::make_unique<Session>(io_, h.session_id(), dbs_, std::move(so), log_);
  }
  if (h.role() == wire::ROLE_CAPTURE && session->CaptureBusy((*who)->id)) {
    return Refuse(peer, wire::ERROR_BUSY,
                  "session " + h.session_id() + " already has a live capture node");
  }
  // What is stored of a run new here is read back off this thread first.
  if (std::string why;
      h.role() == wire::ROLE_CAPTURE && !session->CaptureReadBack(h.run_id(), worn, &why)) {
    return Refuse(peer, wire::ERROR_BUSY, why + "; come back in a moment");
  }
  Authenticated(peer);
  peer->socket->set_max_frame(kMaxFrameBytes);
  peer->session = session.get();
  peer->role = h.role();
  peer->credential = (*who)->id;
  peer->name = (*who)->name;
  peer->clinic = (*who)->role == CredentialRole::kClinic;
  const std::string named = "'" + LogText(h.client_name()) + "' (" + RoleName((*who)->role).data() +
                            " credential " + peer->credential + ", " + LogText(peer->name) +
                            ") for session " + h.session_id();
  if (h.role() == wire::ROLE_CAPTURE) {
    wire::Envelope w;
    *w.mutable_welcome() = session->AttachCapture(peer->socket, h.run_id(), peer->credential, worn);
    peer->socket->Send(w);
    log_(peer->socket->peer() + ": capture node " + named);
  } else {
    session->AddViewer(peer->socket, peer->clinic);
    log_(peer->socket->peer() + ": viewer " + named);
  }
}

void ReconstructionServer::OnMessage(Peer* peer, const wire::Envelope& m) {
  peer->heard_us = WallClockMicros();
  if (!peer->session) {
    if (m.body_case() != wire::Envelope::kHello) {
      return Refuse(peer, wire::ERROR_UNEXPECTED, "a connection must start with hello");
    }
    return OnHello(peer, m.hello());
  }
  if (peer->role == wire::ROLE_CAPTURE) peer->session->HeardFromCapture(peer->socket.get());
  switch (m.body_case()) {
    case wire::Envelope::kHeartbeat: {
      wire::Envelope hb;
      hb.mutable_heartbeat()->set_time_us(WallClockMicros());
      peer->socket->Send(hb);
      return;
    }
    case wire::Envelope::kHistoryRequest:
      if (peer->role == wire::ROLE_VIEWER) {
        if (AskedTooSoon(peer)) {
          wire::Envelope e;
          e.mutable_history()->set_error("one history request a second; ask again later");
          peer->socket->Send(e);
          return;
        }
        peer->socket->Send(History(peer->session->id()));
        return;
      }
      break;
    case wire::Envelope::kReplayRequest:
      if (peer->role == wire::ROLE_VIEWER) {
        Replay(peer, m.replay_request());
        return;
      }
      break;
    case wire::Envelope::kAlertAck:
      if (peer->role == wire::ROLE_VIEWER) {
        if (!peer->clinic) {
          // Told, not dropped: a relative's viewer goes on showing the patient.
          wire::Envelope e;
          e.mutable_error()->set_code(wire::ERROR_FORBIDDEN);
          e.mutable_error()->set_message("only clinic staff acknowledge or close alerts");
          peer->socket->Send(e);
          return;
        }
        // Recorded under the credential's name, whatever the viewer typed.
        if (Status s = peer->session->OnAlertAck(m.alert_ack(), peer->name, peer->socket.get());
            !s) {
          wire::Envelope e;
          e.mutable_error()->set_code(wire::ERROR_STORAGE);
          e.mutable_error()->set_message(s.error().message);
          peer->socket->Send(e);
        }
        return;
      }
      break;
    case wire::Envelope::kSamples:
      if (peer->role == wire::ROLE_CAPTURE) {
        peer->session->OnSamples(peer->socket.get(), m.samples());
        return;
      }
      break;
    default:
      break;
  }
  Refuse(peer, wire::ERROR_UNEXPECTED,
         "unexpected message " + std::to_string(m.body_case()) + " from a " +
             (peer->role == wire::ROLE_CAPTURE ? "capture node" : "viewer"));
}

bool ReconstructionServer::AskedTooSoon(Peer* peer) {
  const double now = SteadySeconds();  // a wall clock step is no reason to answer, or not
  return !history_asks_.try_emplace(peer->credential, kHistoryBurst, 1.0, now)
              .first->second.Take(now);
}

namespace {

void RefuseReplay(FramedSocket& socket, int64_t recording, const std::string& why) {
  wire::Envelope e;
  e.mutable_replay_status()->set_recording(recording);
  e.mutable_replay_status()->set_error(why);
  socket.Send(e);
}

}  // namespace

void ReconstructionServer::Replay(Peer* peer, const wire::ReplayRequest& request) {
  if (peer->replay) return peer->replay->Control(request);
  if (peer->replay_opening) {
    peer->replay_request = request;  // the newest wish counts once it is open
    return;
  }
  auto refuse = [&](const std::string& why) {
    RefuseReplay(*peer->socket, request.recording(), why);
  };
  if (AskedTooSoon(peer)) return refuse("one history request a second; ask again later");
  HistoryStore* store = options_.session.history;
  if (!store) return refuse("this server keeps no history");
  const auto replays = std::count_if(peers_.begin(), peers_.end(), [&](const auto& p) {
    return (p.second->replay || p.second->replay_opening) && p.second->session == peer->session;
  });
  if (static_cast<size_t>(replays) >= kReplaysPerSession) {
    return refuse("this patient's recordings are being replayed " + std::to_string(replays) +
                  " times already; try again later");
  }
  Result<std::vector<RecordingRow>> rows = store->Recordings(peer->session->id());
  if (!rows) return refuse(rows.error().message);
  auto row = std::find_if(rows->begin(), rows->end(),
                          [&](const RecordingRow& r) { return r.id == request.recording(); });
  if (row == rows->end()) {
    return refuse("no recording " + std::to_string(request.recording()) + " for this patient");
  }
  if (row->state == "recording") {
    return refuse("recording " + std::to_string(request.recording()) +
                  " is still being recorded: it can be replayed once its take ends");
  }
  peer->replay_opening = true;
  peer->replay_request = request;
  std::erase_if(opening_, [](const std::future<void>& f) {
    return f.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
  });
  opening_.push_back(std::async(
      std::launch::async,
      [this, alive = std::weak_ptr<char>(alive_),
       socket = std::weak_ptr<FramedSocket>(peer->socket),
       path = std::filesystem::path(row->folder) / "poses.bvh", recording = request.recording()] {
        // A few at a time: each reads a whole file.
        static std::counting_semaphore<> openers(2);
        openers.acquire();
        auto frames = std::make_shared<Result<BvhFrameReader>>(Error{"not opened"});
        try {
          *frames = BvhFrameReader::Open(path);
        } catch (const std::exception& e) {  // out of memory for the index
          *frames = Error{path.string() + ": cannot be opened: " + e.what()};
        }
        openers.release();
        asio::post(io_, [this, alive, socket, recording, frames] {
          if (alive.lock()) Opened(socket, recording, std::move(*frames));
        });
      }));
}

void ReconstructionServer::Opened(const std::weak_ptr<FramedSocket>& socket, int64_t recording,
                                  Result<BvhFrameReader> frames) {
  const std::shared_ptr<FramedSocket> s = socket.lock();
  auto it = s ? peers_.find(s.get()) : peers_.end();
  if (it == peers_.end() || !it->second->replay_opening) return;  // gone meanwhile
  Peer* peer = it->second.get();
  peer->replay_opening = false;
  if (!frames) {
    log_(s->peer() + ": recording " + std::to_string(recording) +
         " cannot be replayed: " + frames.error().message);
    // Where the server keeps its data is not the viewer's to know.
    std::string why = frames.error().message;
    const std::string data = (options_.session.data_dir / "").string();
    for (size_t at; !data.empty() && (at = why.find(data)) != std::string::npos;)
      why.erase(at, data.size());
    return RefuseReplay(*s, recording, why);
  }
  if (!frames->skeleton().SameHierarchy(db_.skeleton) || frames->frame_count() == 0) {
    return RefuseReplay(
        *s, recording,
        "recording " + std::to_string(recording) + " is not a recording of this server's skeleton");
  }
  // From now on this connection watches the recording, not the live session.
  peer->session->RemoveViewer(s.get());
  peer->replay = std::make_shared<ReplayStream>(io_, s, recording, std::move(*frames),
                                                db_.mapping.metres_per_unit);
  log_(s->peer() + ": replaying recording " + std::to_string(recording));
  wire::ReplayRequest request = peer->replay_request;
  request.set_recording(recording);
  peer->replay->Control(request);
}

wire::Envelope ReconstructionServer::History(const std::string& patient) {
  wire::Envelope e;
  wire::HistoryReply* h = e.mutable_history();
  HistoryStore* store = options_.session.history;
  if (!store) {
    h->set_error("this server keeps no history");
    return e;
  }
  Result<std::vector<RecordingRow>> recordings = store->Recordings(patient);
  Result<std::vector<DailySummary>> days = store->Days(patient);
  Result<std::vector<AlertRow>> alerts = store->Alerts(patient, false);
  if (!recordings || !days || !alerts) {
    h->set_error(!recordings ? recordings.error().message
                 : !days     ? days.error().message
                             : alerts.error().message);
    return e;
  }
  // The newest of each: a patient's years of history never outgrow a frame.
  const auto newest = [](const auto& rows, size_t keep, uint32_t* older) {
    *older = static_cast<uint32_t>(rows.size() > keep ? rows.size() - keep : 0);
    return std::span(rows).subspan(*older);
  };
  uint32_t older = 0;
  for (const RecordingRow& r : newest(*recordings, kHistoryRecordings, &older)) {
    wire::RecordingInfo* w = h->add_recordings();
    w->set_id(r.id);
    w->set_started_time_us(r.started_us);
    w->set_ended_time_us(r.ended_us);
    w->set_state(r.state);
    w->set_poses(r.poses);
    w->set_folder(r.folder);
  }
  h->set_older_recordings(older);
  for (const DailySummary& d : newest(*days, kHistoryDays, &older)) {
    wire::DaySummary* w = h->add_days();
    w->set_day(d.day);
    for (const auto& [label, s] : d.activity.seconds) (*w->mutable_seconds())[label] = s;
    w->set_sit_to_stand(d.activity.sit_to_stand);
    w->set_walking_seconds(d.activity.walking_seconds);
    w->set_steps(d.activity.steps);
    w->set_alerts(d.alerts);
    for (const auto& [posture, s] : d.posture_seconds) (*w->mutable_posture_seconds())[posture] = s;
  }
  h->set_older_days(older);
  for (const AlertRow& a : newest(*alerts, kHistoryAlerts, &older)) {
    AlertRowToWire(a, h->add_alerts());
  }
  h->set_older_alerts(older);
  return e;
}

void ReconstructionServer::Tick() {
  timer_.expires_after(std::chrono::seconds(1));
  timer_.async_wait([this](std::error_code ec) {
    if (ec || stopped_) return;
    const int64_t now = WallClockMicros();
    for (auto& [key, peer] : peers_) {
      if (!peer->session && (now - peer->since_us) * 1e-6 > options_.hello_timeout_seconds) {
        Refuse(peer.get(), wire::ERROR_UNEXPECTED, "no hello");
      } else if (peer->socket->paused()) {
        peer->heard_us = now;  // not read on purpose (backpressure): not silent
      } else if ((now - peer->heard_us) * 1e-6 > options_.idle_timeout_seconds) {
        peer->socket->Close("silent for " + std::to_string(int(options_.idle_timeout_seconds)) +
                            " s");
      }
    }
    if (options_.owners) {
      // A session whose capture node is here stays owned; one another server took is let go.
      for (auto& [id, session] : sessions_) {
        if (session->capture_connected()) options_.owners->Holds(id);
      }
      for (const std::string& id : options_.owners->Lost()) {
        if (auto it = sessions_.find(id); it != sessions_.end()) {
          it->second->GiveUpCapture("another server owns session " + id + " now");
        }
      }
    }
    for (auto& [id, session] : sessions_) session->Tick();
    // A credential that has not asked for as long as its burst takes to come back.
    std::erase_if(history_asks_,
                  [now = SteadySeconds()](const auto& e) { return e.second.Full(now); });
    if (options_.credential_counts) ShareCredentialCounts();
    Tick();
  });
}

std::map<std::string, uint32_t> ReconstructionServer::OpenByCredential() const {
  std::map<std::string, uint32_t> open;
  for (const auto& [key, peer] : peers_) {
    if (peer->session && Counts(peer->socket)) ++open[peer->credential];
  }
  return open;
}

void ReconstructionServer::ShareCredentialCounts() {
  std::map<std::string, uint32_t> open = OpenByCredential();
  const double now = SteadySeconds();
  std::map<std::string, double> over_since;
  for (auto& [credential, here] : open) {
    const uint32_t elsewhere = options_.credential_counts->Elsewhere(credential);
    if (here + elsewhere <= kConnectionsPerCredential) continue;
    const auto was = over_limit_since_.find(credential);
    const double since = over_since[credential] =
        was == over_limit_since_.end() ? now : was->second;
    // Connections made since the others could have said theirs: an older
    // one was let in when the cluster's count was known to be below. Unless
    // it stays above longer than a dead server is counted: then the count
    // was not known (two sides of a partition each let their own in).
    const bool settled = now - since >= kOverLimitSeconds;
    std::vector<Peer*> newest;
    for (auto& [key, peer] : peers_) {
      if (peer->session && Counts(peer->socket) && peer->credential == credential &&
          (settled || now - peer->welcomed_s < CredentialCounts::kForgetSeconds)) {
        newest.push_back(peer.get());
      }
    }
    std::sort(newest.begin(), newest.end(),
              [](const Peer* a, const Peer* b) { return a->welcomed_s > b->welcomed_s; });
    // This server's share of the excess: the others, seeing the same, cut theirs.
    const uint32_t excess = here + elsewhere - kConnectionsPerCredential;
    const uint32_t cut = (excess * here + here + elsewhere - 1) / (here + elsewhere);
    for (size_t i = 0; i < newest.size() && i < cut; ++i) {
      Refuse(newest[i], wire::ERROR_TOO_MANY,
             "this credential holds more than " + std::to_string(kConnectionsPerCredential) +
                 " connections over the cluster's servers");
      --here;
    }
  }
  over_limit_since_ = std::move(over_since);
  options_.credential_counts->Share(open);
}

void ReconstructionServer::Reload(Credentials credentials) {
  credentials_ = std::move(credentials);
  for (auto& [key, peer] : peers_) {
    if (!peer->session) continue;
    const Credential* c = credentials_.Find(peer->credential);
    if (c && !c->revoked && c->Covers(peer->session->id()) && c->connection_role() == peer->role) {
      peer->name = c->name;
      peer->clinic = c->role == CredentialRole::kClinic;
      continue;
    }
    wire::Envelope e;
    e.mutable_error()->set_code(wire::ERROR_BAD_TOKEN);
    e.mutable_error()->set_message("credential revoked");
    log_(peer->socket->peer() + ": credential " + peer->credential + " revoked, disconnected");
    peer->socket->CloseWith(&e, "credential revoked");
  }
}

void ReconstructionServer::Stop() {
  if (stopped_) return;
  stopped_ = true;
  // Its viewers reconnect elsewhere at once: not counted here for seconds more.
  if (options_.credential_counts) options_.credential_counts->Share({});
  std::error_code ec;
  acceptor_.close(ec);
  timer_.cancel();
  for (auto& [id, session] : sessions_) session->Close();
  wire::Envelope bye;
  bye.mutable_error()->set_code(wire::ERROR_SHUTTING_DOWN);
  bye.mutable_error()->set_message("the server is shutting down");
  for (auto& [key, peer] : peers_) peer->socket->CloseWith(&bye, "server stopping");
}

std::vector<std::pair<std::string, SessionCounters>> ReconstructionServer::counters() const {
  std::vector<std::pair<std::string, SessionCounters>> out;
  for (const auto& [id, s] : sessions_) out.emplace_back(id, s->counters());
  return out;
}

}  // namespace posewatch
