#pragma once
// A live ReconstructionServer on loopback (xia database, sessions from a
// tokens text) and blocking test clients with read timeouts, so a test can
// never hang: what the server tests share.

#include <sys/socket.h>

#include <functional>
#include <future>
#include <mutex>
#include <optional>
#include <thread>

#include <gtest/gtest.h>

#include "server/database/database_cache.h"
#include "server/net/reconstruction_server.h"
#include "tests/support/test_paths.h"

namespace posewatch::testing {

class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    DatabaseParams params;
    params.features = FeatureSet::kAccOri;
    Result<OpenedDatabase> db = OpenDatabase({MocapDir() / "xia"}, params, SkeletonDir(), "-");
    ASSERT_TRUE(db.ok()) << db.error().message;
    db_ = new OpenedDatabase(std::move(*db));
  }
  static void TearDownTestSuite() {
    delete db_;
    db_ = nullptr;
  }

  void SetUp() override { StartServer(); }
  void TearDown() override {
    StopServer();
    dbs_.reset();  // waits for a set being built, which logs to log_
  }

  // Options a test may change before StartServer().
  ServerOptions DefaultOptions() const {
    ServerOptions o;
    o.listen = {"127.0.0.1", "0"};
    o.session.data_dir = scratch_.path();
    // The tests' runs are small and read back at once, however loaded the
    // machine: a node is refused for reading only where a test asks for it.
    o.session.read_back_wait_seconds = 10;
    return o;
  }
  // The credentials of session ward-3: two capture devices, a nurse, a relative.
  void MakeCredentials() {
    auto add = [&](const char* name, CredentialRole role, std::vector<std::string> sessions) {
      Result<std::string> t = credentials_.Add(name, role, sessions);
      EXPECT_TRUE(t.ok()) << t.error().message;
      return t ? *t : std::string();
    };
    capture_token_ = add("ward-3 laptop", CredentialRole::kCapture, {"ward-3"});
    other_capture_token_ = add("spare laptop", CredentialRole::kCapture, {"ward-3"});
    clinic_token_ = add("Nurse Jo", CredentialRole::kClinic, {"*"});
    family_token_ = add("Sam (son)", CredentialRole::kFamily, {"ward-3"});
  }
  void StartServer(std::optional<ServerOptions> options = std::nullopt) {
    if (credentials_.all().empty()) MakeCredentials();
    // A fresh io_context for each server: nothing queued for the last one runs on.
    io_ = std::make_unique<asio::io_context>();
    if (!dbs_) {
      // Other sets of remotes get theirs built from the same takes, on first use.
      dbs_ = std::make_unique<DatabaseSets>(
          db_->db, DatabaseSource{{MocapDir() / "xia"}, db_->db.params, SkeletonDir(), "-"},
          [this](const std::string& line) {
            std::lock_guard lock(log_mutex_);
            log_.push_back(line);
          });
    }
    server_ = std::make_unique<ReconstructionServer>(*io_, *dbs_, credentials_,
                                                     options ? *options : DefaultOptions(),
                                                     [this](const std::string& line) {
                                                       std::lock_guard lock(log_mutex_);
                                                       log_.push_back(line);
                                                     });
    ASSERT_TRUE(server_->Start().ok());
    thread_ = std::thread([this] { io_->run(); });
  }
  void StopServer() {
    if (!server_) return;
    asio::post(*io_, [this] { server_->Stop(); });
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    io_->stop();
    thread_.join();
    server_.reset();
  }
  // Runs F on the server's thread and waits for it.
  template <class F>
  auto OnServer(F&& f) {
    std::packaged_task<decltype(f())()> task(std::forward<F>(f));
    auto result = task.get_future();
    asio::post(*io_, [&task] { task(); });
    return result.get();
  }
  SessionCounters Counters(const std::string& session = "ward-3") {
    return OnServer([&] {
      for (const auto& [id, c] : server_->counters()) {
        if (id == session) return c;
      }
      return SessionCounters{};
    });
  }
  std::vector<std::string> LogLines() {
    std::lock_guard lock(log_mutex_);
    return log_;
  }

  asio::ip::tcp::socket Connect() {
    asio::ip::tcp::socket s(client_io_);
    s.connect({asio::ip::make_address("127.0.0.1"), server_->port()});
    timeval tv{5, 0};
    setsockopt(s.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    return s;
  }
  static void Write(asio::ip::tcp::socket& s, const std::string& bytes) {
    std::error_code ec;
    asio::write(s, asio::buffer(bytes), ec);
  }
  static void Send(asio::ip::tcp::socket& s, const wire::Envelope& e) {
    std::string bytes;
    ASSERT_TRUE(AppendFrame(e, &bytes).ok());
    Write(s, bytes);
  }
  static std::string Hello(uint32_t version, wire::Role role, const std::string& session,
                           const std::string& token, uint64_t run_id = 0,
                           const std::string& client_name = "test",
                           const std::vector<uint32_t>& sites = {}) {
    wire::Envelope e;
    for (uint32_t site : sites) e.mutable_hello()->add_sites(site);
    e.mutable_hello()->set_protocol_version(version);
    e.mutable_hello()->set_role(role);
    e.mutable_hello()->set_session_id(session);
    e.mutable_hello()->set_token(token);
    e.mutable_hello()->set_run_id(run_id);
    e.mutable_hello()->set_client_name(client_name);
    std::string bytes;
    EXPECT_TRUE(AppendFrame(e, &bytes).ok());
    return bytes;
  }
  // SITES: the remotes the node says it wears (none: the server's default set).
  std::string CaptureHello(uint64_t run_id = 7, const std::vector<SensorSite>& sites = {}) {
    std::vector<uint32_t> ids;
    for (SensorSite site : sites) ids.push_back(static_cast<uint32_t>(site));
    return Hello(kProtocolVersion, wire::ROLE_CAPTURE, "ward-3", capture_token_, run_id, "test",
                 ids);
  }
  std::string ViewerHello(const std::string& token = "") {
    return Hello(kProtocolVersion, wire::ROLE_VIEWER, "ward-3",
                 token.empty() ? clinic_token_ : token);
  }
  static std::vector<SensorSite> FiveRemotes() {
    return {SensorSite::kLeftWrist, SensorSite::kRightWrist, SensorSite::kLeftAnkle,
            SensorSite::kRightAnkle, SensorSite::kChest};
  }
  // COUNT frames of SITES (the five remotes) from sequence FIRST, 100 Hz from T0_US.
  static wire::Envelope Batch(uint64_t first, int count, int64_t t0_us = 1'000'000,
                              const std::vector<SensorSite>& sites = FiveRemotes()) {
    wire::Envelope e;
    for (int f = 0; f < count; ++f) {
      for (SensorSite site : sites) {
        wire::SensorSample* s = e.mutable_samples()->add_samples();
        s->set_site(static_cast<uint32_t>(site));
        s->set_sequence(first + f);
        s->set_host_time_us(t0_us + static_cast<int64_t>(first - 1 + f) * 10'000);
        SensorReading r;
        r.accel = {0, 9.81, 0};
        ReadingToWire(r, s);
      }
    }
    e.mutable_samples()->set_sent_time_us(WallClockMicros());
    return e;
  }

  // Messages until the server closes the connection (or the timeout).
  static std::vector<wire::Envelope> ReadUntilClosed(asio::ip::tcp::socket& s, bool* closed) {
    std::vector<wire::Envelope> got;
    FrameDecoder decoder;
    std::array<uint8_t, 65536> buf;
    *closed = false;
    for (;;) {
      std::error_code ec;
      const size_t n = s.read_some(asio::buffer(buf), ec);
      if (ec) {
        *closed = ec == asio::error::eof || ec == asio::error::connection_reset;
        return got;
      }
      decoder.Feed(std::span<const uint8_t>(buf.data(), n));
      wire::Envelope e;
      for (Result<bool> r = decoder.Next(&e); r.ok() && *r; r = decoder.Next(&e)) got.push_back(e);
    }
  }
  // What a viewer had been sent (read for 0.3 s), and whether the server closed it.
  static std::vector<wire::Envelope> Drained(asio::ip::tcp::socket& s, bool* closed) {
    s.non_blocking(true);  // a blocking read would wait for the next message, however long
    std::vector<wire::Envelope> got;
    FrameDecoder decoder;
    std::array<uint8_t, 65536> buf;
    *closed = false;
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
    while (!*closed && std::chrono::steady_clock::now() < until) {
      std::error_code ec;
      const size_t n = s.read_some(asio::buffer(buf), ec);
      *closed = ec == asio::error::eof || ec == asio::error::connection_reset;
      if (ec == asio::error::would_block)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      decoder.Feed(std::span<const uint8_t>(buf.data(), ec ? 0 : n));
      wire::Envelope e;
      for (Result<bool> r = decoder.Next(&e); r.ok() && *r; r = decoder.Next(&e)) got.push_back(e);
    }
    return got;
  }
  static bool Has(const std::vector<wire::Envelope>& got, wire::Envelope::BodyCase kind) {
    return std::any_of(got.begin(), got.end(),
                       [kind](const wire::Envelope& e) { return e.body_case() == kind; });
  }

  // Reads messages until one satisfies PRED (or the socket's timeout).
  static std::optional<wire::Envelope> ReadUntil(
      asio::ip::tcp::socket& s, FrameDecoder* decoder,
      const std::function<bool(const wire::Envelope&)>& pred) {
    std::array<uint8_t, 65536> buf;
    for (int i = 0; i < 2000; ++i) {
      wire::Envelope e;
      for (Result<bool> r = decoder->Next(&e); r.ok() && *r; r = decoder->Next(&e)) {
        if (pred(e)) return e;
      }
      std::error_code ec;
      const size_t n = s.read_some(asio::buffer(buf), ec);
      if (ec) return std::nullopt;
      decoder->Feed(std::span<const uint8_t>(buf.data(), n));
    }
    return std::nullopt;
  }
  // Expects an Error with CODE on S, then the close; returns its message.
  std::string ExpectRefusedOn(asio::ip::tcp::socket& s, wire::ErrorCode code) {
    bool closed = false;
    std::vector<wire::Envelope> got = ReadUntilClosed(s, &closed);
    EXPECT_TRUE(closed);
    if (got.empty() || !got.back().has_error()) {
      ADD_FAILURE() << "no error before the close";
      return "";
    }
    EXPECT_EQ(got.back().error().code(), code) << got.back().error().message();
    EXPECT_FALSE(got.back().error().message().empty());
    return got.back().error().message();
  }
  std::string ExpectRefused(const std::string& bytes, wire::ErrorCode code) {
    asio::ip::tcp::socket s = Connect();
    Write(s, bytes);
    return ExpectRefusedOn(s, code);
  }
  // The positions an Ack or Welcome carries, as site -> sequence.
  static std::map<uint32_t, uint64_t> Positions(
      const google::protobuf::RepeatedPtrField<wire::StreamPosition>& p) {
    std::map<uint32_t, uint64_t> out;
    for (const wire::StreamPosition& s : p) out[s.site()] = s.sequence();
    return out;
  }

  // Waits for an Ack whose chest position reaches SEQUENCE.
  static bool AwaitAck(asio::ip::tcp::socket& s, FrameDecoder* d, uint64_t sequence) {
    constexpr uint32_t chest = static_cast<uint32_t>(SensorSite::kChest);
    return ReadUntil(s, d,
                     [&](const wire::Envelope& e) {
                       return e.has_ack() && Positions(e.ack().received())[chest] >= sequence;
                     })
        .has_value();
  }
  // The server still answers a viewer's heartbeat.
  static void ExpectServing(asio::ip::tcp::socket& viewer, FrameDecoder* d) {
    wire::Envelope hb;
    hb.mutable_heartbeat()->set_time_us(1);
    Send(viewer, hb);
    EXPECT_TRUE(ReadUntil(viewer, d, [](const wire::Envelope& e) { return e.has_heartbeat(); }))
        << "the viewer is no longer served";
  }

  static OpenedDatabase* db_;
  ScratchDir scratch_;
  Credentials credentials_;
  std::string capture_token_, other_capture_token_, clinic_token_, family_token_;
  std::unique_ptr<DatabaseSets> dbs_;
  std::unique_ptr<asio::io_context> io_;
  asio::io_context client_io_;
  std::unique_ptr<ReconstructionServer> server_;
  std::thread thread_;
  std::mutex log_mutex_;
  std::vector<std::string> log_;
};

inline OpenedDatabase* ServerTest::db_ = nullptr;

}  // namespace posewatch::testing
