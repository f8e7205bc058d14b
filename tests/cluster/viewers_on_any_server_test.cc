// Two servers of a cluster on one NATS: a patient's capture node on one,
// a viewer of the patient on the other. The viewer sees the capture
// server's poses, status and alerts, and acknowledges its alerts there.

#include <nats/nats.h>

#include <gtest/gtest.h>

#include "server/cluster/nats_credential_counts.h"
#include "server/cluster/nats_relay.h"
#include "tests/server/server_fixture.h"
#include "tests/support/two_relays.h"

namespace posewatch::testing {
namespace {

class ViewersOnAnyServer : public ServerTest {
 protected:
  ViewersOnAnyServer() : relays_(scratch_.path() / "nats") {}
  void SetUp() override {
    ASSERT_NO_FATAL_FAILURE(relays_.Start());
    relay_a_ = relays_.a.get();
    relay_b_ = relays_.b.get();
    for (auto [history, dir] : {std::pair{&history_a_, "a"}, {&history_b_, "b"}}) {
      Result<std::unique_ptr<HistoryStore>> h = HistoryStore::Open(scratch_.path() / dir);
      ASSERT_TRUE(h) << h.error().message;
      *history = std::move(*h);
    }
    for (auto [counts, connection, name] :
         {std::tuple{&counts_a_, relays_.a_connection.get(), "server-a"},
          {&counts_b_, relays_.b_connection.get(), "server-b"}}) {
      Result<std::unique_ptr<NatsCredentialCounts>> c =
          NatsCredentialCounts::Create(*connection, name, [](const std::string&) {});
      ASSERT_TRUE(c) << c.error().message;
      *counts = std::move(*c);
    }
    // Server A (the fixture's), which gets the capture node.
    ServerOptions a = DefaultOptions();
    a.credential_counts = counts_a_.get();
    a.session.data_dir = scratch_.path() / "a";
    a.session.history = history_a_.get();
    a.session.relay = relay_a_;
    a.session.offline_alert_seconds = 1;
    StartServer(a);
    // Server B, which gets the viewer.
    ServerOptions b = DefaultOptions();
    b.session.data_dir = scratch_.path() / "b";
    b.session.history = history_b_.get();
    b.session.relay = relay_b_;
    b.credential_counts = counts_b_.get();
    server_b_ = std::make_unique<ReconstructionServer>(io_b_, *dbs_, credentials_, b,
                                                       [this](const std::string& line) {
                                                         std::lock_guard lock(log_mutex_);
                                                         log_.push_back(line);
                                                       });
    ASSERT_TRUE(server_b_->Start().ok());
    thread_b_ = std::thread([this] { io_b_.run(); });
  }
  void TearDown() override {
    if (server_b_) {
      asio::post(io_b_, [this] { server_b_->Stop(); });
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      io_b_.stop();
      thread_b_.join();
      server_b_.reset();
    }
    ServerTest::TearDown();
  }
  asio::ip::tcp::socket ConnectToB() {
    asio::ip::tcp::socket s(client_io_);
    s.connect({asio::ip::make_address("127.0.0.1"), server_b_->port()});
    timeval tv{5, 0};
    setsockopt(s.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    return s;
  }

  // A viewer of the patient at B, welcomed and following the relay.
  asio::ip::tcp::socket ViewerAtB(FrameDecoder* decoder) {
    asio::ip::tcp::socket viewer = ConnectToB();
    Write(viewer, ViewerHello());
    EXPECT_TRUE(ReadUntil(viewer, decoder, [](const wire::Envelope& e) { return e.has_status(); }));
    // B follows the relay once its viewer is in; poses published before that are missed.
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    natsConnection_Flush(relays_.b_connection->get());
    return viewer;
  }
  // The patient's capture node at A, 299 samples in.
  asio::ip::tcp::socket TakeAtA() {
    asio::ip::tcp::socket capture = Connect();
    FrameDecoder cd;
    Write(capture, CaptureHello());
    EXPECT_TRUE(ReadUntil(capture, &cd, [](const wire::Envelope& e) { return e.has_welcome(); }));
    for (uint64_t first = 1; first < 300; first += 20) Send(capture, Batch(first, 20));
    EXPECT_TRUE(AwaitAck(capture, &cd, 299));
    return capture;
  }
  static std::optional<wire::Envelope> OfflineAlert(asio::ip::tcp::socket& viewer,
                                                    FrameDecoder* decoder) {
    return ReadUntil(viewer, decoder, [](const wire::Envelope& e) {
      return e.has_alert() && e.alert().kind() == "capture_offline";
    });
  }

  // A viewer of the patient with CREDENTIAL, at A or B: its hello sent, not awaited.
  asio::ip::tcp::socket FamilyViewer(bool at_b) {
    asio::ip::tcp::socket s = at_b ? ConnectToB() : Connect();
    Write(s, ViewerHello(family_token_));
    return s;
  }
  TwoRelays relays_;
  std::unique_ptr<NatsCredentialCounts> counts_a_, counts_b_;
  NatsRelay* relay_a_ = nullptr;
  NatsRelay* relay_b_ = nullptr;
  std::unique_ptr<HistoryStore> history_a_, history_b_;
  asio::io_context io_b_;
  std::unique_ptr<ReconstructionServer> server_b_;
  std::thread thread_b_;
};

TEST_F(ViewersOnAnyServer, AViewerSeesTheCaptureServersSessionAndAcknowledgesItsAlertsThere) {
  // B's own history has an open alert of the patient, with the id A's first will have.
  Result<int64_t> own_alert = history_b_->AddAlert(
      0, "ward-3", {"remote_lost", AlertSeverity::kWarning, 1.0, "from before", {}}, 1);
  ASSERT_TRUE(own_alert) << own_alert.error().message;
  ASSERT_EQ(*own_alert, 1);
  asio::ip::tcp::socket viewer = ConnectToB();
  FrameDecoder vd;
  Write(viewer, ViewerHello());
  std::optional<wire::Envelope> own =
      ReadUntil(viewer, &vd, [](const wire::Envelope& e) { return e.has_status(); });
  ASSERT_TRUE(own);
  EXPECT_FALSE(own->status().capture_connected()) << "B has no capture node, and says so";
  // B follows the relay once its viewer is in; poses published before that are missed.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  natsConnection_Flush(relays_.b_connection->get());

  asio::ip::tcp::socket capture = TakeAtA();

  std::optional<wire::Envelope> pose =
      ReadUntil(viewer, &vd, [](const wire::Envelope& e) { return e.has_pose(); });
  ASSERT_TRUE(pose) << "no pose relayed from A";
  EXPECT_GT(pose->pose().server_time_us(), 0);
  EXPECT_TRUE(ReadUntil(viewer, &vd, [](const wire::Envelope& e) {
    return e.has_status() && e.status().capture_connected() && e.status().viewers() == 1;
  })) << "A's status, with B's own viewer count";

  // The node goes silent mid-take: A raises capture_offline, stored in A's history.
  capture.close();
  std::optional<wire::Envelope> alert = OfflineAlert(viewer, &vd);
  ASSERT_TRUE(alert) << "no alert relayed from A";
  Result<std::vector<AlertRow>> at_a = history_a_->Alerts("ward-3", true);
  ASSERT_TRUE(at_a);
  ASSERT_EQ(at_a->size(), 1u);
  EXPECT_EQ(at_a->front().id, 1) << "the id B's own alert has";
  EXPECT_NE(alert->alert().id(), 1u) << "B's viewers know A's alert by an id of B's";
  Result<std::vector<AlertRow>> at_b = history_b_->Alerts("ward-3", false);
  ASSERT_TRUE(at_b);
  EXPECT_EQ(at_b->size(), 1u) << "B stores nothing of A's alerts";

  // Acknowledged at B's viewer: stored in A's history, then shown.
  wire::Envelope ack;
  ack.mutable_alert_ack()->set_id(alert->alert().id());
  Send(viewer, ack);
  std::optional<wire::Envelope> update = ReadUntil(viewer, &vd, [&](const wire::Envelope& e) {
    return e.has_alert() && e.alert().id() == alert->alert().id() &&
           e.alert().state() == wire::ALERT_ACKNOWLEDGED;
  });
  ASSERT_TRUE(update) << "the acknowledgement did not come back from A";
  EXPECT_EQ(update->alert().acknowledged_by(), "Nurse Jo");
  at_a = history_a_->Alerts("ward-3", false);
  ASSERT_TRUE(at_a);
  ASSERT_EQ(at_a->size(), 1u);
  EXPECT_EQ(at_a->front().state, "acknowledged");
  EXPECT_EQ(at_a->front().acknowledged_by, "Nurse Jo");
  at_b = history_b_->Alerts("ward-3", false);
  ASSERT_TRUE(at_b);
  ASSERT_EQ(at_b->size(), 1u);
  EXPECT_EQ(at_b->front().state, "open") << "B's own alert 1 is not A's";

  // A viewer joining B later is shown the open alert and A's status.
  asio::ip::tcp::socket late = ConnectToB();
  FrameDecoder ld;
  Write(late, ViewerHello());
  EXPECT_TRUE(ReadUntil(late, &ld, [&](const wire::Envelope& e) {
    return e.has_alert() && e.alert().id() == alert->alert().id();
  }));
  std::optional<wire::Envelope> status =
      ReadUntil(late, &ld, [](const wire::Envelope& e) { return e.has_status(); });
  ASSERT_TRUE(status);
  EXPECT_FALSE(status->status().take_ended()) << "A's take goes on";
  EXPECT_EQ(status->status().viewers(), 2);
  EXPECT_EQ(relay_a_->refused() + relay_b_->refused(), 0u);
}

TEST_F(ViewersOnAnyServer, AnAcknowledgementTheRaisingServerDoesNotAnswerIsSaidNotStored) {
  FrameDecoder vd;
  asio::ip::tcp::socket viewer = ViewerAtB(&vd);
  asio::ip::tcp::socket capture = TakeAtA();
  capture.close();
  std::optional<wire::Envelope> alert = OfflineAlert(viewer, &vd);
  ASSERT_TRUE(alert) << "no alert relayed from A";
  // Answered: acknowledged at A, and no complaint after.
  wire::Envelope ack;
  ack.mutable_alert_ack()->set_id(alert->alert().id());
  Send(viewer, ack);
  ASSERT_TRUE(ReadUntil(viewer, &vd, [&](const wire::Envelope& e) {
    return e.has_alert() && e.alert().state() == wire::ALERT_ACKNOWLEDGED;
  }));
  // A can no longer hear it: the viewer is told, within the 5 s, nothing is shown
  // closed, and A's history still has it acknowledged, not closed.
  natsConnection_Close(relays_.a_connection->get());
  ack.mutable_alert_ack()->set_close(true);
  const auto sent = std::chrono::steady_clock::now();
  Send(viewer, ack);
  bool closed_shown = false;
  // B's status comes every second: given up on after 10 s.
  std::optional<wire::Envelope> error = ReadUntil(viewer, &vd, [&](const wire::Envelope& e) {
    closed_shown |= e.has_alert() && e.alert().state() == wire::ALERT_CLOSED;
    return e.has_error() || std::chrono::steady_clock::now() - sent > std::chrono::seconds(10);
  });
  ASSERT_TRUE(error && error->has_error()) << "the viewer was never told";
  EXPECT_EQ(error->error().code(), wire::ERROR_STORAGE);
  EXPECT_NE(error->error().message().find(
                "alert " + std::to_string(alert->alert().id()) +
                " not closed: server server-a, which raised it, did not confirm in 5 s"),
            std::string::npos)
      << error->error().message();
  // Not the answered acknowledgement's, which would come 5 s after it.
  EXPECT_GE(std::chrono::steady_clock::now() - sent, std::chrono::seconds(5));
  EXPECT_LT(std::chrono::steady_clock::now() - sent, std::chrono::seconds(8));
  EXPECT_FALSE(closed_shown);
  Result<std::vector<AlertRow>> at_a = history_a_->Alerts("ward-3", false);
  ASSERT_TRUE(at_a);
  ASSERT_EQ(at_a->size(), 1u);
  EXPECT_EQ(at_a->front().state, "acknowledged");
  // The link stays: B's status keeps coming.
  EXPECT_TRUE(ReadUntil(viewer, &vd, [](const wire::Envelope& e) { return e.has_status(); }));
  // B without NATS refuses at once: kept while reconnecting, the
  // acknowledgement could reach A after the viewer was told it had not.
  natsConnection_Close(relays_.b_connection->get());
  const auto refused = std::chrono::steady_clock::now();
  Send(viewer, ack);
  error = ReadUntil(viewer, &vd, [&](const wire::Envelope& e) {
    return e.has_error() || std::chrono::steady_clock::now() - refused > std::chrono::seconds(10);
  });
  ASSERT_TRUE(error && error->has_error());
  EXPECT_NE(error->error().message().find("NATS is not connected at this server"),
            std::string::npos)
      << error->error().message();
  EXPECT_LT(std::chrono::steady_clock::now() - refused, std::chrono::seconds(2));
}

// The node moves from A to B while A lives (its link to A lost): A's take
// stays open, and its capture_offline would stand beside B's live session.
// B's relayed status ends A's take and answers A's alert.
TEST_F(ViewersOnAnyServer, ATakeLeftOpenWhenTheNodeMovedEndsThereAndItsOfflineAlertIsAnswered) {
  asio::ip::tcp::socket viewer = Connect();
  FrameDecoder vd;
  Write(viewer, ViewerHello());
  ASSERT_TRUE(ReadUntil(viewer, &vd, [](const wire::Envelope& e) { return e.has_status(); }));
  asio::ip::tcp::socket capture = TakeAtA();
  capture.close();
  ASSERT_TRUE(OfflineAlert(viewer, &vd));

  asio::ip::tcp::socket moved = ConnectToB();
  FrameDecoder md;
  Write(moved, CaptureHello());
  ASSERT_TRUE(ReadUntil(moved, &md, [](const wire::Envelope& e) { return e.has_welcome(); }));
  // Without the stream B holds nothing of the run: the node sends it all.
  for (uint64_t first = 1; first < 320; first += 20) Send(moved, Batch(first, 20));
  ASSERT_TRUE(AwaitAck(moved, &md, 320));
  std::optional<wire::Envelope> online = ReadUntil(viewer, &vd, [](const wire::Envelope& e) {
    return e.has_alert() && e.alert().kind() == "capture_online";
  });
  ASSERT_TRUE(online) << "A's viewer was not told the node is back elsewhere";
  EXPECT_NE(online->alert().message().find("server server-b"), std::string::npos)
      << online->alert().message();
  // A's take is written and over; B's status is what A's viewer sees.
  std::optional<wire::Envelope> status = ReadUntil(viewer, &vd, [](const wire::Envelope& e) {
    return e.has_status() && e.status().capture_connected();
  });
  ASSERT_TRUE(status) << "B's status not shown at A";
  EXPECT_FALSE(status->status().take_ended());
  Result<std::vector<RecordingRow>> takes = history_a_->Recordings("ward-3");
  for (int i = 0; i < 50; ++i) {
    takes = history_a_->Recordings("ward-3");
    ASSERT_TRUE(takes) << takes.error().message;
    if (takes->size() == 1 && takes->front().state == "complete") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_EQ(takes->size(), 1u);
  EXPECT_EQ(takes->front().state, "complete") << "A's take is left open";
  EXPECT_EQ(takes->front().samples, 300 * 5) << "every sample A took";
  Result<std::vector<AlertRow>> at_a = history_a_->Alerts("ward-3", false);
  ASSERT_TRUE(at_a);
  ASSERT_EQ(at_a->size(), 2u);
  EXPECT_EQ(at_a->back().event.kind, "capture_online");
}

// One credential may hold 16 connections over the cluster, not 16 at
// each server: an attacker with a family's credential gets no more for
// the clinic running more servers.
TEST_F(ViewersOnAnyServer, ACredentialsConnectionsAreCountedOverTheServers) {
  std::vector<asio::ip::tcp::socket> at_a;
  for (int i = 0; i < 16; ++i) {
    at_a.push_back(FamilyViewer(false));
    FrameDecoder d;
    ASSERT_TRUE(
        ReadUntil(at_a.back(), &d, [](const wire::Envelope& e) { return e.has_welcome(); }));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // A has said its count
  asio::ip::tcp::socket refused = FamilyViewer(true);
  bool closed = false;
  std::vector<wire::Envelope> got = Drained(refused, &closed);
  ASSERT_TRUE(closed && !got.empty() && got.back().has_error());
  EXPECT_EQ(got.back().error().code(), wire::ERROR_TOO_MANY);
  EXPECT_NE(got.back().error().message().find("(16 at other servers)"), std::string::npos)
      << got.back().error().message();
  // Six leave A: B lets one in once A has said so.
  for (int i = 0; i < 6; ++i) at_a[i].close();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  asio::ip::tcp::socket welcomed = FamilyViewer(true);
  FrameDecoder d;
  EXPECT_TRUE(ReadUntil(welcomed, &d, [](const wire::Envelope& e) { return e.has_welcome(); }));
}

// Connections made at both servers at once, before either has heard of the
// other's, are cut back to the limit once they have.
TEST_F(ViewersOnAnyServer, ConnectionsMadeAtTwoServersAtOnceAreCutBackToTheLimit) {
  std::vector<asio::ip::tcp::socket> viewers;
  for (int i = 0; i < 20; ++i) {
    asio::ip::tcp::socket s = i % 2 ? ConnectToB() : Connect();
    viewers.push_back(std::move(s));
  }
  const std::string hello = ViewerHello(family_token_);
  for (asio::ip::tcp::socket& s : viewers) Write(s, hello);  // within a few milliseconds
  std::this_thread::sleep_for(std::chrono::seconds(4));
  int open = 0, cut = 0;
  for (asio::ip::tcp::socket& s : viewers) {
    bool closed = false;
    const std::vector<wire::Envelope> got = Drained(s, &closed);
    if (!closed) {
      EXPECT_TRUE(Has(got, wire::Envelope::kStatus)) << "an open viewer not served";
      ++open;
      continue;
    }
    ASSERT_FALSE(got.empty());
    EXPECT_EQ(got.back().error().code(), wire::ERROR_TOO_MANY) << got.back().error().message();
    cut += Has(got, wire::Envelope::kWelcome);
  }
  EXPECT_LE(open, 16) << "the credential holds more than its connections over the cluster";
  EXPECT_GE(open, 14) << "more were cut than the limit asks";
  EXPECT_GT(cut, 0) << "none was welcomed, then cut";
  std::printf("connections open %d, welcomed then cut %d\n", open, cut);
}

}  // namespace
}  // namespace posewatch::testing
