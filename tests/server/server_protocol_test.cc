// The server's door: every wrong hello, garbage and oversized frames get an
// Error message and a closed connection, while a good viewer of the same
// session keeps being served.

#include <lo/lo.h>

#include <algorithm>
#include <map>

#include "proto/vmc/vmc_pose.h"
#include "tests/server/server_fixture.h"
#include "tests/support/fake_replicas.h"
#include "tests/support/osc_args.h"

namespace posewatch {
namespace {

using ServerProtocol = testing::ServerTest;

TEST_F(ServerProtocol, WrongHellosAreRefusedWithAReason) {
  ExpectRefused(Hello(kProtocolVersion + 1, wire::ROLE_VIEWER, "ward-3", clinic_token_),
                wire::ERROR_BAD_VERSION);
  ExpectRefused(Hello(kProtocolVersion, wire::ROLE_UNSPECIFIED, "ward-3", clinic_token_),
                wire::ERROR_BAD_ROLE);
  // An unknown session and a wrong token read the same: ids cannot be probed.
  EXPECT_EQ(ExpectRefused(Hello(kProtocolVersion, wire::ROLE_VIEWER, "ward-4", family_token_),
                          wire::ERROR_BAD_TOKEN),
            ExpectRefused(Hello(kProtocolVersion, wire::ROLE_CAPTURE, "ward-3", "bad"),
                          wire::ERROR_BAD_TOKEN));
}

TEST_F(ServerProtocol, PlaintextListensOnLoopbackOnly) {
  for (const char* host : {"0.0.0.0", "::"}) {
    ServerOptions o = DefaultOptions();
    o.listen = {host, "0"};
    asio::io_context io;
    DatabaseSets dbs(db_->db);
    ReconstructionServer plain(io, dbs, credentials_, o, [](const std::string&) {});
    Status s = plain.Start();
    ASSERT_FALSE(s.ok()) << host;
    EXPECT_NE(s.error().message.find("TLS"), std::string::npos) << s.error().message;
  }
}

TEST_F(ServerProtocol, BadReconstructionOptionsAreRefusedAtStart) {
  ServerOptions o = DefaultOptions();
  o.session.reconstructor.candidates = o.session.reconstructor.k + 1;
  asio::io_context io;
  DatabaseSets dbs(db_->db);
  ReconstructionServer server(io, dbs, credentials_, o, [](const std::string&) {});
  Status s = server.Start();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("reconstruction options: need k >= 1"), std::string::npos)
      << s.error().message;
}

TEST_F(ServerProtocol, GarbageAndOversizedFramesAreRefused) {
  ExpectRefused(std::string("\x00\x00\x00\x05\xff\xff\xff\xff\xff", 9), wire::ERROR_MALFORMED);
  ExpectRefused(std::string("\x7f\xff\xff\xff", 4), wire::ERROR_MALFORMED);
  wire::Envelope hb;
  hb.mutable_heartbeat()->set_time_us(1);
  std::string not_hello;
  ASSERT_TRUE(AppendFrame(hb, &not_hello).ok());
  ExpectRefused(not_hello, wire::ERROR_UNEXPECTED);
}

TEST_F(ServerProtocol, BadPeersDoNotDisturbAGoodViewer) {
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  ExpectRefused(Hello(kProtocolVersion, wire::ROLE_VIEWER, "ward-3", "bad"), wire::ERROR_BAD_TOKEN);
  ExpectRefused(std::string("\x00\x00\x00\x02\x0a\xff", 6), wire::ERROR_MALFORMED);
  // An invalid sample from a capture node closes that node only.
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello());
  wire::Envelope batch;
  wire::SensorSample* s = batch.mutable_samples()->add_samples();
  s->set_site(99);
  s->set_sequence(1);
  std::string bytes;
  ASSERT_TRUE(AppendFrame(batch, &bytes).ok());
  Write(node, bytes);
  bool closed = false;
  std::vector<wire::Envelope> node_got = ReadUntilClosed(node, &closed);
  EXPECT_TRUE(closed);
  ASSERT_FALSE(node_got.empty());
  EXPECT_EQ(node_got.back().error().code(), wire::ERROR_MALFORMED);
  EXPECT_NE(node_got.back().error().message().find("site 99"), std::string::npos);

  // The viewer got its welcome, the skeleton and status, and still gets
  // answers: a heartbeat is echoed.
  wire::Envelope hb;
  hb.mutable_heartbeat()->set_time_us(1);
  bytes.clear();
  ASSERT_TRUE(AppendFrame(hb, &bytes).ok());
  Write(viewer, bytes);
  FrameDecoder decoder;
  std::array<uint8_t, 65536> buf;
  bool welcome = false, skeleton = false, heartbeat = false;
  for (int i = 0; i < 50 && !heartbeat; ++i) {
    std::error_code ec;
    const size_t n = viewer.read_some(asio::buffer(buf), ec);
    ASSERT_FALSE(ec) << ec.message();
    decoder.Feed(std::span<const uint8_t>(buf.data(), n));
    wire::Envelope e;
    for (Result<bool> r = decoder.Next(&e); r.ok() && *r; r = decoder.Next(&e)) {
      welcome |= e.has_welcome();
      skeleton |= e.has_skeleton();
      heartbeat |= e.has_heartbeat();
      // The mapping's humanoid bones go with it, for the viewers' VMC out.
      if (e.has_skeleton()) {
        EXPECT_EQ(e.skeleton().joints(0).humanoid(), "Hips");
      }
    }
  }
  EXPECT_TRUE(welcome);
  EXPECT_TRUE(skeleton);
  EXPECT_TRUE(heartbeat);
}

TEST_F(ServerProtocol, AnAcknowledgementFromOneViewerIsSeenByAnother) {
  asio::ip::tcp::socket a = Connect(), b = Connect();
  Write(a, ViewerHello());
  Write(b, ViewerHello());
  FrameDecoder da, db;
  const auto welcome = [](const wire::Envelope& e) { return e.has_welcome(); };
  ASSERT_TRUE(ReadUntil(a, &da, welcome));
  ASSERT_TRUE(ReadUntil(b, &db, welcome));

  // A capture node whose left ankle remote reports a low battery.
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello());
  wire::Envelope batch;
  for (int f = 0; f < 60; ++f) {
    for (SensorSite site : {SensorSite::kLeftWrist, SensorSite::kRightWrist, SensorSite::kLeftAnkle,
                            SensorSite::kRightAnkle, SensorSite::kChest}) {
      wire::SensorSample* s = batch.mutable_samples()->add_samples();
      s->set_site(static_cast<uint32_t>(site));
      s->set_sequence(f + 1);
      s->set_host_time_us(1000000 + f * 10000);
      SensorReading r;
      r.accel = {0, 9.81, 0};
      ReadingToWire(r, s);
      if (site == SensorSite::kLeftAnkle) s->set_flags(wire::SAMPLE_BATTERY_LOW);
    }
  }
  std::string bytes;
  ASSERT_TRUE(AppendFrame(batch, &bytes).ok());
  Write(node, bytes);

  const auto battery = [](const wire::Envelope& e) {
    return e.has_alert() && e.alert().kind() == "battery_low";
  };
  std::optional<wire::Envelope> seen_a = ReadUntil(a, &da, battery);
  ASSERT_TRUE(seen_a);
  EXPECT_EQ(seen_a->alert().state(), wire::ALERT_OPEN);
  ASSERT_TRUE(ReadUntil(b, &db, battery));

  wire::Envelope ack;
  ack.mutable_alert_ack()->set_id(seen_a->alert().id());
  ack.mutable_alert_ack()->set_by("Dr Nobody");  // typed: ignored
  bytes.clear();
  ASSERT_TRUE(AppendFrame(ack, &bytes).ok());
  Write(a, bytes);
  std::optional<wire::Envelope> seen_b = ReadUntil(b, &db, [&](const wire::Envelope& e) {
    return e.has_alert() && e.alert().id() == seen_a->alert().id() &&
           e.alert().state() == wire::ALERT_ACKNOWLEDGED;
  });
  ASSERT_TRUE(seen_b);
  EXPECT_EQ(seen_b->alert().acknowledged_by(), "Nurse Jo");  // the credential's name

  // A relative may watch but not acknowledge: the welcome says so (the
  // viewer words its banner by it), a try is refused, and it stays connected.
  asio::ip::tcp::socket family = Connect();
  Write(family, ViewerHello(family_token_));
  FrameDecoder df;
  std::optional<wire::Envelope> family_welcome = ReadUntil(family, &df, welcome);
  ASSERT_TRUE(family_welcome);
  EXPECT_FALSE(family_welcome->welcome().may_acknowledge());
  ack.mutable_alert_ack()->set_close(true);
  Send(family, ack);
  std::optional<wire::Envelope> no =
      ReadUntil(family, &df, [](const wire::Envelope& e) { return e.has_error(); });
  ASSERT_TRUE(no);
  EXPECT_EQ(no->error().code(), wire::ERROR_FORBIDDEN);
  ExpectServing(family, &df);

  // A viewer that connects later sees it, acknowledged (not closed).
  asio::ip::tcp::socket c = Connect();
  Write(c, ViewerHello());
  FrameDecoder dc;
  std::optional<wire::Envelope> staff = ReadUntil(c, &dc, welcome);
  ASSERT_TRUE(staff);
  EXPECT_TRUE(staff->welcome().may_acknowledge());
  std::optional<wire::Envelope> seen_c = ReadUntil(c, &dc, battery);
  ASSERT_TRUE(seen_c);
  EXPECT_EQ(seen_c->alert().state(), wire::ALERT_ACKNOWLEDGED);
}

// A link that blackholes stays open until the idle timeout (15 s): the clinic
// is told after offline_alert_seconds of silence, and told again when the
// same link speaks.
TEST_F(ServerProtocol, ASilentCaptureLinkIsAlertedWhileStillOpen) {
  StopServer();
  ServerOptions o = DefaultOptions();
  o.session.offline_alert_seconds = 2;  // over the 1 s tick: the heartbeat is seen
  o.idle_timeout_seconds = 30;
  StartServer(o);
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  FrameDecoder dv;
  ASSERT_TRUE(ReadUntil(viewer, &dv, [](const wire::Envelope& e) { return e.has_welcome(); }));

  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello());
  FrameDecoder dn;
  ASSERT_TRUE(ReadUntil(node, &dn, [](const wire::Envelope& e) { return e.has_welcome(); }));
  Send(node, Batch(1, 20));
  const auto sent = std::chrono::steady_clock::now();
  const auto alert = [](const char* kind) {
    return [kind](const wire::Envelope& e) { return e.has_alert() && e.alert().kind() == kind; };
  };
  ASSERT_TRUE(ReadUntil(viewer, &dv, alert("capture_offline")));
  EXPECT_LT(std::chrono::steady_clock::now() - sent, std::chrono::seconds(10));

  wire::Envelope hb;
  hb.mutable_heartbeat()->set_time_us(WallClockMicros());
  Send(node, hb);
  // Without a new hello: only the link that stayed open can bring it back.
  ASSERT_TRUE(ReadUntil(viewer, &dv, alert("capture_online")));
}

// Which sessions a test's cluster says this server owns, and who asked.
struct CountingOwners : SessionOwners {
  std::vector<std::string> asked;
  bool Holds(const std::string& session) override {
    asked.push_back(session);
    return true;
  }
  std::string Owner(const std::string&) override { return "server-a"; }
  std::vector<std::string> Lost() override { return {}; }
};

// A server that is full refuses another patient's node busy, before taking
// its lease, so that in a cluster it goes on to the next server. A patient
// whose link dropped keeps its place for a while; then it is another's.
TEST_F(ServerProtocol, AServerWithItsPatientsRefusesAnotherOnesCaptureNodeBusy) {
  StopServer();
  Result<std::string> ward4 =
      credentials_.Add("ward-4 laptop", CredentialRole::kCapture, {"ward-4"});
  ASSERT_TRUE(ward4) << ward4.error().message;
  CountingOwners owners;
  ServerOptions o = DefaultOptions();
  o.max_patients = 1;
  o.patient_place_seconds = 1.5;
  o.owners = &owners;
  StartServer(o);
  const auto answer = [](asio::ip::tcp::socket& s) {
    FrameDecoder d;
    return ReadUntil(s, &d,
                     [](const wire::Envelope& e) { return e.has_welcome() || e.has_error(); });
  };
  const auto other_patient = [&] {
    asio::ip::tcp::socket s = Connect();
    Write(s, Hello(kProtocolVersion, wire::ROLE_CAPTURE, "ward-4", *ward4, 9));
    return std::pair{answer(s), std::move(s)};
  };
  asio::ip::tcp::socket first = Connect();
  Write(first, CaptureHello());
  std::optional<wire::Envelope> w = answer(first);
  ASSERT_TRUE(w && w->has_welcome());
  Send(first, Batch(1, 20));
  FrameDecoder fd;
  ASSERT_TRUE(AwaitAck(first, &fd, 20));

  auto [refused, other] = other_patient();
  ASSERT_TRUE(refused && refused->has_error());
  EXPECT_EQ(refused->error().code(), wire::ERROR_BUSY);
  EXPECT_NE(refused->error().message().find("as many patients as it may (1)"), std::string::npos)
      << refused->error().message();
  EXPECT_EQ(std::count(owners.asked.begin(), owners.asked.end(), "ward-4"), 0)
      << "a full server took the lease of a patient it refused";
  // Its viewers are not patients.
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  w = answer(viewer);
  ASSERT_TRUE(w && w->has_welcome());
  // The patient here loses its link: its place is kept, and it comes back.
  first.close();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  auto [kept, other2] = other_patient();
  ASSERT_TRUE(kept && kept->has_error()) << "another took the place of a patient just gone";
  asio::ip::tcp::socket again = Connect();
  Write(again, CaptureHello());
  w = answer(again);
  ASSERT_TRUE(w && w->has_welcome()) << "the patient already here is refused";
  // Gone for longer than its place is kept: the other patient is taken.
  again.close();
  std::optional<wire::Envelope> taken;
  const auto gone = std::chrono::steady_clock::now();
  while (!(taken && taken->has_welcome()) &&
         std::chrono::steady_clock::now() - gone < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    taken = other_patient().first;
  }
  ASSERT_TRUE(taken && taken->has_welcome());
  EXPECT_GE(std::chrono::steady_clock::now() - gone, std::chrono::milliseconds(1400));
}

// A run new to the server is read back off its io thread (an hour of it
// takes seconds): its node is asked to come back, and everyone else is
// served meanwhile.
TEST_F(ServerProtocol, ACaptureNodeWhoseRunIsBeingReadBackIsAskedToComeBack) {
  StopServer();
  testing::FakeReplicas replicas;
  std::promise<void> stream_read;
  replicas.state->gate = stream_read.get_future().share();
  ServerOptions o = DefaultOptions();
  o.session.replicas = &replicas;
  o.session.read_back_wait_seconds = 0.05;
  StartServer(o);
  const auto answer = [](asio::ip::tcp::socket& s) {
    FrameDecoder d;
    return ReadUntil(s, &d,
                     [](const wire::Envelope& e) { return e.has_welcome() || e.has_error(); });
  };
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello());
  std::optional<wire::Envelope> w = answer(node);
  ASSERT_TRUE(w && w->has_error());
  EXPECT_EQ(w->error().code(), wire::ERROR_BUSY);
  EXPECT_NE(w->error().message().find("reading back what is stored of run 7"), std::string::npos)
      << w->error().message();
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  w = answer(viewer);
  ASSERT_TRUE(w && w->has_welcome()) << "the server waited for the read";
  stream_read.set_value();
  std::optional<wire::Envelope> welcomed;
  for (int tries = 0; tries < 50 && !(welcomed && welcomed->has_welcome()); ++tries) {
    asio::ip::tcp::socket again = Connect();
    Write(again, CaptureHello());
    welcomed = answer(again);
    if (welcomed && welcomed->has_welcome()) {
      Send(again, Batch(1, 20));
      FrameDecoder d;
      OnServer([&] {  // acknowledged once the replica holds the batch too
        replicas.state->held = 1;
        replicas.state->changed();
      });
      EXPECT_TRUE(AwaitAck(again, &d, 20));
    }
  }
  ASSERT_TRUE(welcomed && welcomed->has_welcome());
  EXPECT_EQ(replicas.state->runs, 1);
}

// Owners that hold every session, until the test says another server does.
struct ToggledOwners : SessionOwners {
  std::atomic<bool> held{true};
  bool Holds(const std::string&) override { return held; }
  std::string Owner(const std::string&) override { return held ? "" : "server-b"; }
  std::vector<std::string> Lost() override { return {}; }
};

// A run read back while this server held the session, then not: another
// server may have stored more of it meanwhile, so it is read again.
TEST_F(ServerProtocol, ARunReadBackIsReadAgainAfterAnotherServerHeldTheSession) {
  StopServer();
  testing::FakeReplicas replicas;
  std::promise<void> stream_read;
  replicas.state->gate = stream_read.get_future().share();
  ToggledOwners owners;
  ServerOptions o = DefaultOptions();
  o.session.replicas = &replicas;
  o.session.read_back_wait_seconds = 0.05;
  o.owners = &owners;
  StartServer(o);
  const auto hello = [&] {
    asio::ip::tcp::socket s = Connect();
    Write(s, CaptureHello());
    FrameDecoder d;
    std::optional<wire::Envelope> got =
        ReadUntil(s, &d, [](const wire::Envelope& e) { return e.has_welcome() || e.has_error(); });
    return got ? *got : wire::Envelope();
  };
  wire::Envelope first = hello();
  ASSERT_TRUE(first.has_error());
  EXPECT_NE(first.error().message().find("reading back"), std::string::npos);
  owners.held = false;
  wire::Envelope elsewhere = hello();
  ASSERT_TRUE(elsewhere.has_error());
  EXPECT_NE(elsewhere.error().message().find("owned by another server"), std::string::npos);
  stream_read.set_value();
  owners.held = true;
  // The read of before is not used: the node's hello starts another.
  for (int tries = 0; tries < 50 && !hello().has_welcome(); ++tries)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(replicas.state->runs, 2);
}

// The other servers' connections as the test says they are, and what this one said.
struct FakeCounts : CredentialCounts {
  std::mutex mutex;
  std::map<std::string, uint32_t> elsewhere;
  std::vector<std::map<std::string, uint32_t>> shared;
  void Share(const std::map<std::string, uint32_t>& open) override {
    std::lock_guard lock(mutex);
    shared.push_back(open);
  }
  uint32_t Elsewhere(const std::string& credential) override {
    std::lock_guard lock(mutex);
    auto it = elsewhere.find(credential);
    return it == elsewhere.end() ? 0 : it->second;
  }
  void Set(const std::string& credential, uint32_t n) {
    std::lock_guard lock(mutex);
    elsewhere[credential] = n;
  }
  std::map<std::string, uint32_t> LastShared() {
    std::lock_guard lock(mutex);
    return shared.empty() ? std::map<std::string, uint32_t>() : shared.back();
  }
};

// Past the cluster's limit, only a credential's connections made since the
// other servers could have said theirs are cut, newest first, and no one
// else's; what is left is what the server says.
TEST_F(ServerProtocol, OnlyACredentialsNewestConnectionsPastTheClustersLimitAreCut) {
  StopServer();
  FakeCounts counts;
  ServerOptions o = DefaultOptions();
  o.credential_counts = &counts;
  StartServer(o);
  const std::string family = credentials_.all()[3].id;  // Sam's
  const auto welcomed = [](asio::ip::tcp::socket& s) {
    FrameDecoder d;
    return ReadUntil(s, &d, [](const wire::Envelope& e) { return e.has_welcome(); }).has_value();
  };
  // N more of the family's viewers, each welcomed.
  const auto family_viewers = [&](std::vector<asio::ip::tcp::socket>* into, int n) {
    for (int i = 0; i < n; ++i) {
      into->push_back(Connect());
      Write(into->back(), ViewerHello(family_token_));
      EXPECT_TRUE(welcomed(into->back()));
    }
  };
  std::vector<asio::ip::tcp::socket> aged;
  family_viewers(&aged, 10);
  asio::ip::tcp::socket nurse = Connect();
  Write(nurse, ViewerHello());
  ASSERT_TRUE(welcomed(nurse));
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello());
  ASSERT_TRUE(welcomed(node));
  std::this_thread::sleep_for(
      std::chrono::duration<double>(CredentialCounts::kForgetSeconds + 0.2));
  counts.Set(family, 4);
  std::vector<asio::ip::tcp::socket> young;
  family_viewers(&young, 2);
  asio::ip::tcp::socket past = Connect();
  Write(past, ViewerHello(family_token_));
  bool closed = false;
  std::vector<wire::Envelope> got = Drained(past, &closed);
  ASSERT_TRUE(closed && !got.empty() && got.back().has_error());
  EXPECT_NE(got.back().error().message().find("16 connections open already (4 at other servers)"),
            std::string::npos)
      << got.back().error().message();
  // Another server says 10 more: 22 over the cluster. Only the two young are cut.
  counts.Set(family, 10);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  for (asio::ip::tcp::socket& s : young) {
    got = Drained(s, &closed);
    ASSERT_TRUE(closed && !got.empty()) << "a connection past the limit was kept";
    EXPECT_EQ(got.back().error().code(), wire::ERROR_TOO_MANY);
  }
  // Within the limit again before older ones may be cut (a credential above
  // it for 5 s is cut back whatever their age).
  counts.Set(family, 6);
  for (asio::ip::tcp::socket* s : {&aged[0], &aged[9], &nurse, &node}) {
    Drained(*s, &closed);
    EXPECT_FALSE(closed) << "an older connection, or another credential's, was cut";
  }
  std::map<std::string, uint32_t> said = counts.LastShared();
  EXPECT_EQ(said[family], 10u);
  EXPECT_EQ(said.size(), 3u) << "the nurse's, the capture node's and the family's";
  // A server that stops says it holds none: its viewers go elsewhere at once.
  StopServer();
  EXPECT_TRUE(counts.LastShared().empty());
}

// After a NATS partition heals, a credential may hold more than its limit
// over the cluster with every connection old: each side let its own in.
// Once that has lasted longer than the counts take to settle, the newest are
// cut, whatever their age.
TEST_F(ServerProtocol, ACredentialLongAboveTheClustersLimitIsCutBackHoweverOldItsConnections) {
  StopServer();
  FakeCounts counts;
  ServerOptions o = DefaultOptions();
  o.credential_counts = &counts;
  o.idle_timeout_seconds = 60;  // the viewers say nothing for longer than the default
  StartServer(o);
  const std::string family = credentials_.all()[3].id;  // Sam's
  std::vector<asio::ip::tcp::socket> viewers;
  for (int i = 0; i < 12; ++i) {
    viewers.push_back(Connect());
    Write(viewers.back(), ViewerHello(family_token_));
    FrameDecoder d;
    ASSERT_TRUE(
        ReadUntil(viewers.back(), &d, [](const wire::Envelope& e) { return e.has_welcome(); }));
  }
  std::this_thread::sleep_for(
      std::chrono::duration<double>(CredentialCounts::kForgetSeconds + 0.2));
  // The other side of the partition let 8 in: 20 over the cluster.
  counts.Set(family, 8);
  const auto healed = std::chrono::steady_clock::now();
  const auto shared_here = [&] { return counts.LastShared()[family]; };
  while (shared_here() == 12 &&
         std::chrono::steady_clock::now() - healed < std::chrono::seconds(10))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - healed).count(),
            CredentialCounts::kForgetSeconds + 1)
      << "old connections were cut before the cluster's count could have settled";
  // Its share, then the rest: the fake other server cuts none of its own.
  while (shared_here() > 8 && std::chrono::steady_clock::now() - healed < std::chrono::seconds(12))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(shared_here(), 8u);
  bool closed = false;
  for (size_t i = 0; i < viewers.size(); ++i) {
    std::vector<wire::Envelope> got = Drained(viewers[i], &closed);
    EXPECT_EQ(closed, i >= 8) << "viewer " << i << ": not the newest cut";
    if (closed) {
      ASSERT_FALSE(got.empty());
      EXPECT_EQ(got.back().error().code(), wire::ERROR_TOO_MANY);
    }
  }
  StopServer();  // it tells COUNTS that it stops
}

struct VmcBundle {
  float time;  // /VMC/Ext/T: the pose's
  std::map<std::string, glm::dquat> bones;
};

int OnVmcBone(const char* path, const char* types, lo_arg** argv, int argc, lo_message,
              void* data) {
  auto* bundles = static_cast<std::vector<VmcBundle>*>(data);
  const std::string p = path;
  if (p == "/VMC/Ext/T" && argc == 1 && types[0] == 'f')
    bundles->push_back({testing::OscFloat(argv[0]), {}});
  if (p == "/VMC/Ext/Bone/Pos" && argc == 8 && types[0] == 's' && !bundles->empty()) {
    bundles->back().bones[testing::OscString(argv[0])] =
        glm::dquat(testing::OscFloat(argv[7]), testing::OscFloat(argv[4]),
                   testing::OscFloat(argv[5]), testing::OscFloat(argv[6]));
  }
  return 0;
}

// A session with --vmc feeds an avatar tool: the bones of every pose, whose
// rotations are the pose a viewer of the session received.
TEST_F(ServerProtocol, ASessionsPosesGoToItsAvatarToolOverVmc) {
  lo_server receiver = lo_server_new(nullptr, nullptr);
  ASSERT_NE(receiver, nullptr);
  std::vector<VmcBundle> bundles;
  lo_server_add_method(receiver, nullptr, nullptr, OnVmcBone, &bundles);
  StopServer();
  ServerOptions o = DefaultOptions();
  o.vmc["ward-3"] = "127.0.0.1:" + std::to_string(lo_server_get_port(receiver));
  StartServer(o);

  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  FrameDecoder dv;
  std::optional<wire::Envelope> skeleton =
      ReadUntil(viewer, &dv, [](const wire::Envelope& e) { return e.has_skeleton(); });
  ASSERT_TRUE(skeleton);
  Result<SkeletonInfo> info = SkeletonFromWire(skeleton->skeleton());
  ASSERT_TRUE(info.ok()) << info.error().message;
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello());
  for (uint64_t first = 1; first <= 200; first += 50) Send(node, Batch(first, 50));
  std::optional<wire::Envelope> pose =
      ReadUntil(viewer, &dv, [](const wire::Envelope& e) { return e.has_pose(); });
  ASSERT_TRUE(pose);
  // The bundle of the pose the viewer got (UDP may drop some; matched by time).
  const auto of_pose = [&] {
    return std::find_if(bundles.begin(), bundles.end(), [&](const VmcBundle& b) {
      return b.time == static_cast<float>(pose->pose().time()) && !b.bones.empty();
    });
  };
  for (int i = 0; i < 300 && of_pose() == bundles.end(); ++i) {
    lo_server_recv_noblock(receiver, 10);
  }
  for (int i = 0; i < 20; ++i) lo_server_recv_noblock(receiver, 5);  // that bundle whole
  lo_server_free(receiver);
  ASSERT_NE(of_pose(), bundles.end());

  // The bones the mapping names, once each.
  const std::map<std::string, glm::dquat>& bones = of_pose()->bones;
  size_t humanoid = 0;
  for (const std::string& h : info->humanoid) humanoid += !h.empty();
  EXPECT_EQ(bones.size(), humanoid);
  for (const std::string& h : info->humanoid) {
    if (!h.empty()) {
      EXPECT_EQ(bones.count(h), 1u) << h;
    }
  }
  // Down the humanoid chain, they compose to the viewer's pose from the
  // rig's T-pose (x mirrored).
  glm::dvec3 root;
  std::vector<glm::dquat> local;
  PoseFromWire(pose->pose(), &root, &local);
  const Skeleton& sk = info->skeleton;
  std::vector<glm::dquat> global(sk.joints.size());
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    global[j] = sk.joints[j].parent < 0 ? local[j] : global[sk.joints[j].parent] * local[j];
  }
  Result<VmcPose> reference = VmcPose::Create(*info);
  ASSERT_TRUE(reference.ok()) << reference.error().message;
  const glm::dquat g =
      global[sk.Find("LeftLeg")] * glm::inverse(reference->t_pose(sk.Find("LeftLeg")));
  const glm::dquat chain = bones.at("Hips") * bones.at("LeftUpperLeg") * bones.at("LeftLowerLeg");
  EXPECT_GT(std::abs(glm::dot(chain, glm::dquat(g.w, g.x, -g.y, -g.z))), 1 - 1e-4);
}
}  // namespace
}  // namespace posewatch
