// What a person holding a valid session token did to a running server, each
// attack replayed: none may crash it, stall it, or lose or forge a sample,
// and a good viewer of the same session is served throughout.

#include <fcntl.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>

#include "common/bvh/bvh_writer.h"
#include "common/util/file_io.h"
#include "proto/sample_log.h"
#include "tests/server/server_fixture.h"

namespace posewatch {
namespace {

class ServerAttacks : public testing::ServerTest {
 protected:
  // Run 7's take as a killed server left it, holding BATCHES.
  void LeaveUnfinishedTake(const std::vector<wire::SampleBatch>& batches) {
    const std::filesystem::path take = scratch_.path() / "ward-3" / "20260101T000000Z-7";
    std::filesystem::create_directories(take);
    ASSERT_TRUE(WriteFileAtomically(take / "run", "7").ok());
    SampleLogWriter w;
    ASSERT_TRUE(w.Open(take / "capture.pwlog", true).ok());
    for (const wire::SampleBatch& b : batches) ASSERT_TRUE(w.Append(b).ok());
    w.Close();
  }
  // Run 7's node back: the chest's sequence its welcome says is held (0: none came).
  uint64_t ResumeRunSeven(asio::ip::tcp::socket& node, FrameDecoder* d) {
    Write(node, CaptureHello(7));
    std::optional<wire::Envelope> welcome =
        ReadUntil(node, d, [](const wire::Envelope& e) { return e.has_welcome(); });
    constexpr auto chest = static_cast<uint32_t>(SensorSite::kChest);
    return welcome ? Positions(welcome->welcome().received())[chest] : 0;
  }
  // The server again with HISTORY, and a family viewer of ward-3 on it.
  asio::ip::tcp::socket FamilyViewerOfAServerWith(HistoryStore* history) {
    StopServer();
    ServerOptions o = DefaultOptions();
    o.session.history = history;
    StartServer(o);
    asio::ip::tcp::socket viewer = Connect();
    Write(viewer, ViewerHello(family_token_));
    return viewer;
  }
  static wire::Envelope HistoryRequest() {
    wire::Envelope ask;
    ask.mutable_history_request();
    return ask;
  }
  static wire::Envelope ReplayRequest(int64_t recording, double speed = 16) {
    wire::Envelope ask;
    ask.mutable_replay_request()->set_recording(recording);
    ask.mutable_replay_request()->set_speed(speed);
    return ask;
  }
  // A recording of ward-3 in HISTORY whose poses.bvh is FRAMES frames of the
  // server's skeleton, frame f's root at x = f; its id.
  int64_t RecordingOf(HistoryStore& history, int frames) {
    const std::filesystem::path folder = scratch_.path() / "ward-3" / "20260101T000000Z-7";
    std::filesystem::create_directories(folder);
    Take take;
    take.skeleton = db_->db.skeleton;
    take.frame_time = 0.01;
    take.frame_count = frames;
    take.values.assign(static_cast<size_t>(frames) * take.skeleton.channel_count, 0.0);
    for (int f = 0; f < frames; ++f) take.Frame(f)[0] = f;
    EXPECT_TRUE(WriteFileAtomically(folder / "poses.bvh", FormatBvh(take)).ok());
    Result<int64_t> id = history.BeginRecording("ward-3", 7, folder, 1'000'000);
    EXPECT_TRUE(id) << id.error().message;
    if (!id) return 0;
    EXPECT_TRUE(history.EndRecording(*id, 2'000'000, frames, frames).ok());
    return *id;
  }
  // What a replay sent until its status says it ended, or failed.
  static std::vector<wire::Envelope> UntilReplayEnds(asio::ip::tcp::socket& viewer,
                                                     FrameDecoder* d) {
    std::vector<wire::Envelope> got;
    while (std::optional<wire::Envelope> e = ReadUntil(viewer, d, [](const wire::Envelope& m) {
             return m.has_pose() || m.has_replay_status();
           })) {
      got.push_back(*e);
      if (e->has_replay_status() &&
          (!e->replay_status().error().empty() ||
           (e->replay_status().paused() && e->replay_status().time() > 0))) {
        break;
      }
    }
    return got;
  }
};

constexpr uint32_t kChestSite = static_cast<uint32_t>(SensorSite::kChest);

TEST_F(ServerAttacks, AHugeAccelerationIsRefusedNeverStoredNorReconstructed) {
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  FrameDecoder vd;
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello());
  wire::Envelope bad = Batch(1, 5);
  bad.mutable_samples()->mutable_samples(7)->mutable_accel()->set_x(1e20f);
  Send(node, bad);
  const std::string why = ExpectRefusedOn(node, wire::ERROR_MALFORMED);
  EXPECT_NE(why.find("accel.x"), std::string::npos) << why;
  ExpectServing(viewer, &vd);

  // The node's next try (the same run, good samples) is taken whole: the
  // refused batch left nothing behind to crash a resumed take.
  asio::ip::tcp::socket again = Connect();
  Write(again, CaptureHello());
  FrameDecoder d;
  Send(again, Batch(1, 50));
  EXPECT_TRUE(AwaitAck(again, &d, 50));
  EXPECT_EQ(Counters().samples, 250u);
}

TEST_F(ServerAttacks, TimestampsOutOfRangeAreRefusedAndAJumpAheadCostsOneStep) {
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  FrameDecoder vd;
  {
    asio::ip::tcp::socket node = Connect();
    Write(node, CaptureHello());
    wire::Envelope bad = Batch(1, 1);
    bad.mutable_samples()->mutable_samples(0)->set_host_time_us(
        std::numeric_limits<int64_t>::min() + 5);
    Send(node, bad);
    EXPECT_NE(ExpectRefusedOn(node, wire::ERROR_MALFORMED).find("host_time_us"), std::string::npos);
  }
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello());
  FrameDecoder d;
  Send(node, Batch(1, 100));
  ASSERT_TRUE(AwaitAck(node, &d, 100));
  // Three hours ahead (1e10 us): within the take's window, and it costs one
  // step, not a million empty frames.
  Send(node, Batch(101, 100, 1'000'000 + 10'000'000'000LL));
  ASSERT_TRUE(AwaitAck(node, &d, 200));
  ExpectServing(viewer, &vd);
  EXPECT_EQ(Counters().samples, 1000u);
  EXPECT_LE(Counters().frames, 210u);
  // True samples after the one stamped ahead are still taken (late, not
  // refused): one bad timestamp cannot shut the node out.
  Send(node, Batch(201, 50));
  ASSERT_TRUE(AwaitAck(node, &d, 250));
  // More than a day ahead is refused.
  Send(node, Batch(251, 1, 1'000'000 + 10'000'000'000LL + 90'000'000'000LL));
  EXPECT_NE(ExpectRefusedOn(node, wire::ERROR_MALFORMED).find("ahead of the take's newest"),
            std::string::npos);
}

TEST_F(ServerAttacks, ASequenceJumpIsRefusedSoNoRealSampleIsTakenForADuplicate) {
  {
    // The node's run id travels in the hello; an impostor reuses it.
    asio::ip::tcp::socket impostor = Connect();
    Write(impostor, CaptureHello(7));
    wire::Envelope jump = Batch(1, 1);
    for (wire::SensorSample& s : *jump.mutable_samples()->mutable_samples()) {
      s.set_sequence((uint64_t{1} << 63) - 10);
    }
    Send(impostor, jump);
    EXPECT_NE(ExpectRefusedOn(impostor, wire::ERROR_MALFORMED).find("sequence jumps"),
              std::string::npos);
  }
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello(7));
  FrameDecoder d;
  for (uint64_t first = 1; first <= 300; first += 50) Send(node, Batch(first, 50));
  ASSERT_TRUE(AwaitAck(node, &d, 300));
  const SessionCounters c = Counters();
  EXPECT_EQ(c.samples, 1500u);
  EXPECT_EQ(c.duplicates, 0u);
}

// A stolen capture token: the impostor sends first, under the real node's
// run and sequence numbers. The real node's samples then arrive as
// "resends" that differ from what is stored: refused, never acknowledged,
// and the clinic is told to revoke the credential.
TEST_F(ServerAttacks, AStolenCaptureTokenIsFoundOutNotTakenForResends) {
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  FrameDecoder dv;
  ASSERT_TRUE(ReadUntil(viewer, &dv, [](const wire::Envelope& e) { return e.has_welcome(); }));
  {
    asio::ip::tcp::socket impostor = Connect();
    Write(impostor, CaptureHello(7));
    FrameDecoder d;
    wire::Envelope forged = Batch(1, 50);
    for (wire::SensorSample& s : *forged.mutable_samples()->mutable_samples()) {
      s.mutable_accel()->set_x(4.0f);
    }
    Send(impostor, forged);
    ASSERT_TRUE(AwaitAck(impostor, &d, 50));
  }
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello(7));
  Send(node, Batch(1, 50));
  const std::string why = ExpectRefusedOn(node, wire::ERROR_CONFLICT);
  EXPECT_NE(why.find("differs from the sample stored"), std::string::npos) << why;
  const std::optional<wire::Envelope> alert = ReadUntil(viewer, &dv, [](const wire::Envelope& e) {
    return e.has_alert() && e.alert().kind() == "capture_conflict";
  });
  ASSERT_TRUE(alert);
  EXPECT_NE(alert->alert().message().find("revoke"), std::string::npos);
  const SessionCounters c = Counters();
  EXPECT_EQ(c.samples, 250u);   // the impostor's, and nothing of the real node's
  EXPECT_EQ(c.duplicates, 0u);  // none of the real samples was taken for a resend
}

// The honest case of the same path: a node sends again what the server has
// (the welcome's positions are resent, not dropped), and it is acknowledged.
TEST_F(ServerAttacks, AResendOfWhatIsStoredIsAcknowledged) {
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello(7));
  FrameDecoder d;
  Send(node, Batch(1, 50));
  ASSERT_TRUE(AwaitAck(node, &d, 50));
  node.close();
  asio::ip::tcp::socket again = Connect();
  Write(again, CaptureHello(7));
  FrameDecoder d2;
  Send(again, Batch(1, 60));
  ASSERT_TRUE(AwaitAck(again, &d2, 60));
  const SessionCounters c = Counters();
  EXPECT_EQ(c.samples, 300u);
  EXPECT_EQ(c.duplicates, 250u);
}

TEST_F(ServerAttacks, ASecondCaptureNodeIsRefusedWhileTheFirstIsLive) {
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello(7));
  FrameDecoder d;
  Send(node, Batch(1, 20));
  ASSERT_TRUE(AwaitAck(node, &d, 20));
  EXPECT_NE(
      ExpectRefused(Hello(kProtocolVersion, wire::ROLE_CAPTURE, "ward-3", other_capture_token_, 8),
                    wire::ERROR_BUSY)
          .find("already has a live capture"),
      std::string::npos);
  // The first node goes on, in the one recording.
  Send(node, Batch(21, 20));
  ASSERT_TRUE(AwaitAck(node, &d, 40));
  size_t takes = 0;
  for (const auto& e : std::filesystem::directory_iterator(scratch_.path() / "ward-3")) {
    takes += e.is_directory();
  }
  EXPECT_EQ(takes, 1u);
}

TEST_F(ServerAttacks, NothingIsAcknowledgedThatTheFullDiskDidNotStore) {
  const std::filesystem::path small = scratch_.path() / "small";
  std::filesystem::create_directories(small);
  if (mount("tmpfs", small.c_str(), "tmpfs", 0, "size=64k") != 0) {
    GTEST_SKIP() << "needs root to mount a small tmpfs: " << std::strerror(errno);
  }
  // Unmounted however the test ends, so the scratch folder can go.
  struct Unmount {
    std::filesystem::path dir;
    ~Unmount() { umount2(dir.c_str(), MNT_DETACH); }
  } unmount{small};
  StopServer();
  ServerOptions o = DefaultOptions();
  o.session.data_dir = small;
  StartServer(o);
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  FrameDecoder vd;
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello());
  FrameDecoder d;
  uint64_t acked = 0;
  std::optional<wire::Envelope> error;
  for (uint64_t first = 1; first <= 2000 && !error; first += 20) {
    Send(node, Batch(first, 20));
    std::optional<wire::Envelope> m = ReadUntil(node, &d, [&](const wire::Envelope& e) {
      return e.has_error() ||
             (e.has_ack() && Positions(e.ack().received())[kChestSite] >= first + 19);
    });
    if (!m) break;
    if (m->has_error()) {
      error = m;
    } else {
      acked = Positions(m->ack().received())[kChestSite];
    }
  }
  ASSERT_TRUE(error) << "the disk never filled";
  EXPECT_EQ(error->error().code(), wire::ERROR_STORAGE);
  EXPECT_NE(error->error().message().find("No space left"), std::string::npos)
      << error->error().message();
  // The viewers were told, and are still served.
  EXPECT_TRUE(ReadUntil(viewer, &vd, [](const wire::Envelope& e) {
    return e.has_alert() && e.alert().kind() == "recording_failed";
  }));
  ExpectServing(viewer, &vd);
  StopServer();
  // Every acknowledged sample is in the capture log.
  uint64_t stored = 0;
  for (const auto& dir : std::filesystem::directory_iterator(small / "ward-3")) {
    Result<SampleLog> log = ReadSampleLog(dir.path() / "capture.pwlog");
    ASSERT_TRUE(log) << log.error().message;
    for (const wire::SampleBatch& b : log->batches) {
      for (const wire::SensorSample& s : b.samples()) {
        if (s.site() == kChestSite) stored = std::max(stored, s.sequence());
      }
    }
  }
  EXPECT_GT(acked, 0u);
  EXPECT_GE(stored, acked);
}

TEST_F(ServerAttacks, LimitsBeforeHello) {
  // A hello far larger than any real one is refused before it is buffered.
  EXPECT_NE(ExpectRefused(
                Hello(kProtocolVersion, wire::ROLE_VIEWER, std::string(100000, 'x'), clinic_token_),
                wire::ERROR_MALFORMED)
                .find("exceeds the limit of 4096"),
            std::string::npos);
  // Connections that never say hello: a few per address, then refused.
  std::vector<asio::ip::tcp::socket> idle;
  for (int i = 0; i < 16; ++i) idle.push_back(Connect());
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  asio::ip::tcp::socket one_more = Connect();
  ExpectRefusedOn(one_more, wire::ERROR_TOO_MANY);
  // Once they go, others are let in.
  idle.clear();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  FrameDecoder d;
  EXPECT_TRUE(ReadUntil(viewer, &d, [](const wire::Envelope& e) { return e.has_welcome(); }));
}

TEST_F(ServerAttacks, NamesCannotForgeOrFloodTheLog) {
  ExpectRefused(Hello(kProtocolVersion, wire::ROLE_VIEWER, "ward-3\nsession p1: alert", "t"),
                wire::ERROR_MALFORMED);
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, Hello(kProtocolVersion, wire::ROLE_VIEWER, "ward-3", clinic_token_, 0,
                      "laptop\nsession ward-3: alert fall: FORGED"));
  FrameDecoder d;
  ASSERT_TRUE(ReadUntil(viewer, &d, [](const wire::Envelope& e) { return e.has_welcome(); }));
  // Who acknowledged is the credential's name: a typed 0.9 MB one goes nowhere.
  wire::Envelope ack;
  ack.mutable_alert_ack()->set_id(1);
  ack.mutable_alert_ack()->set_by(std::string(900'000, 'j'));
  Send(viewer, ack);
  ExpectServing(viewer, &d);
  for (const std::string& line : LogLines()) {
    EXPECT_EQ(line.find('\n'), std::string::npos) << line;
    EXPECT_LT(line.size(), 400u) << line.substr(0, 100);
  }
}

TEST_F(ServerAttacks, ABadRecordInAResumedCaptureLogIsSkippedAndReported) {
  // An older server stored a sample the checks now refuse, then was killed.
  wire::Envelope good = Batch(1, 30), poisoned = Batch(31, 1);
  poisoned.mutable_samples()->mutable_samples(4)->mutable_accel()->set_y(1e20f);
  ASSERT_NO_FATAL_FAILURE(LeaveUnfinishedTake({good.samples(), poisoned.samples()}));

  asio::ip::tcp::socket node = Connect();
  FrameDecoder d;
  // What the log holds stays acknowledged (the node dropped it long ago).
  EXPECT_EQ(ResumeRunSeven(node, &d), 31u);
  Send(node, Batch(32, 20));
  EXPECT_TRUE(AwaitAck(node, &d, 51));
  bool reported = false;
  for (const std::string& line : LogLines()) {
    reported |= line.find("skipped 1 invalid samples") != std::string::npos;
  }
  EXPECT_TRUE(reported);
}

TEST_F(ServerAttacks, AFastNodeIsHeldBackNotBuffered) {
  StopServer();
  ServerOptions o = DefaultOptions();
  o.session.max_queued_frames = 16;  // the reconstruction's queue: the link pauses beyond it
  StartServer(o);
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello());
  FrameDecoder d;
  for (uint64_t first = 1; first <= 1000; first += 100) Send(node, Batch(first, 100));
  EXPECT_TRUE(AwaitAck(node, &d, 1000));
  const SessionCounters c = Counters();
  EXPECT_EQ(c.samples, 5000u);
  // Paused past 16: at most one batch (100 frames) more was taken before the pause.
  EXPECT_GT(c.peak_queue, 16u);
  EXPECT_LE(c.peak_queue, 16u + 100u + 1u);
}

// A server restarted after a long take rebuilds it through the bounded
// queue, a piece at a time, as it takes live frames: queued whole, an hour
// of one patient would be 360,000 frames (about 1 KB each).
TEST_F(ServerAttacks, ALongTakeResumedAfterARestartIsNotQueuedWhole) {
  StopServer();
  std::vector<wire::SampleBatch> take;
  for (uint64_t first = 1; first < 10'000; first += 100)
    take.push_back(Batch(first, 100).samples());
  ASSERT_NO_FATAL_FAILURE(LeaveUnfinishedTake(take));
  ServerOptions o = DefaultOptions();
  o.session.max_queued_frames = 64;
  StartServer(o);
  asio::ip::tcp::socket node = Connect();
  FrameDecoder d;
  EXPECT_EQ(ResumeRunSeven(node, &d), 10'000u);
  Send(node, Batch(10'001, 100));
  EXPECT_TRUE(AwaitAck(node, &d, 10'100));
  const SessionCounters c = Counters();
  // Past 64 the rebuilding pauses: at most one piece (2,000 samples, 400 frames of five remotes)
  // more.
  EXPECT_GT(c.peak_queue, 64u);
  EXPECT_LE(c.peak_queue, 64u + 400u + 1u);
}

TEST_F(ServerAttacks, ARevokedCredentialIsDisconnectedOnReloadAndNobodyElse) {
  asio::ip::tcp::socket nurse = Connect(), son = Connect();
  Write(nurse, ViewerHello());
  Write(son, ViewerHello(family_token_));
  FrameDecoder dn, ds;
  const auto welcome = [](const wire::Envelope& e) { return e.has_welcome(); };
  ASSERT_TRUE(ReadUntil(nurse, &dn, welcome));
  ASSERT_TRUE(ReadUntil(son, &ds, welcome));
  Credentials revoked = credentials_;
  ASSERT_TRUE(revoked.Revoke(revoked.all()[3].id).ok());  // the relative's
  OnServer([&] {
    server_->Reload(revoked);
    return 0;
  });
  EXPECT_NE(ExpectRefusedOn(son, wire::ERROR_BAD_TOKEN).find("revoked"), std::string::npos);
  ExpectServing(nurse, &dn);
  ExpectRefused(ViewerHello(family_token_), wire::ERROR_BAD_TOKEN);
}

TEST_F(ServerAttacks, ACredentialHoldsAFewConnectionsNotTheServersFileDescriptors) {
  std::vector<asio::ip::tcp::socket> screens;
  for (int i = 0; i < 16; ++i) {
    screens.push_back(Connect());
    Write(screens.back(), ViewerHello(family_token_));
    FrameDecoder d;
    ASSERT_TRUE(
        ReadUntil(screens.back(), &d, [](const wire::Envelope& e) { return e.has_welcome(); }));
  }
  EXPECT_NE(
      ExpectRefused(ViewerHello(family_token_), wire::ERROR_TOO_MANY).find("connections open"),
      std::string::npos);
  // Others are not affected.
  asio::ip::tcp::socket nurse = Connect();
  Write(nurse, ViewerHello());
  FrameDecoder d;
  EXPECT_TRUE(ReadUntil(nurse, &d, [](const wire::Envelope& e) { return e.has_welcome(); }));
}

TEST_F(ServerAttacks, TakesOfOneRunInTheSameSecondGetFoldersOfTheirOwn) {
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello());
  FrameDecoder d;
  for (uint64_t first : {1, 11, 21}) {
    wire::Envelope b = Batch(first, 10);
    b.mutable_samples()->set_end_of_take(true);
    Send(node, b);
    ASSERT_TRUE(ReadUntil(
        node, &d, [](const wire::Envelope& e) { return e.has_ack() && e.ack().end_of_take(); }));
  }
  size_t logs = 0;
  for (const auto& e : std::filesystem::directory_iterator(scratch_.path() / "ward-3")) {
    Result<SampleLog> log = ReadSampleLog(e.path() / "capture.pwlog");
    ASSERT_TRUE(log) << log.error().message;
    EXPECT_EQ(log->batches.size(), 1u) << e.path();
    ++logs;
  }
  EXPECT_EQ(logs, 3u);
}

TEST_F(ServerAttacks, AHistoryReplyFitsAFrameHoweverLongTheHistory) {
  testing::ScratchDir history_dir;
  Result<std::unique_ptr<HistoryStore>> history = HistoryStore::Open(history_dir.path());
  ASSERT_TRUE(history) << history.error().message;
  for (int i = 0; i < 2000; ++i) {
    ASSERT_TRUE((*history)
                    ->AddAlert(0, "ward-3",
                               {"battery_low",
                                AlertSeverity::kWarning,
                                i * 1.0,
                                std::string(400, 'm'),
                                {{"battery", 10}}},
                               i)
                    .ok());
  }
  asio::ip::tcp::socket viewer = FamilyViewerOfAServerWith(history->get());
  Send(viewer, HistoryRequest());
  FrameDecoder d;
  std::optional<wire::Envelope> reply =
      ReadUntil(viewer, &d, [](const wire::Envelope& e) { return e.has_history(); });
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->history().alerts_size(), 300);
  EXPECT_EQ(reply->history().older_alerts(), 1700u);
  StopServer();
}

// Each history query reads the history on the io thread: a viewer asking
// in a loop gets a few answers, then one a second, not every patient's
// poses held up.
TEST_F(ServerAttacks, AViewerAskingTheHistoryInALoopIsAnsweredOnceASecond) {
  testing::ScratchDir history_dir;
  Result<std::unique_ptr<HistoryStore>> history = HistoryStore::Open(history_dir.path());
  ASSERT_TRUE(history) << history.error().message;
  asio::ip::tcp::socket viewer = FamilyViewerOfAServerWith(history->get());
  for (int i = 0; i < 20; ++i) Send(viewer, HistoryRequest());
  FrameDecoder d;
  int answered = 0, refused = 0;
  while (answered + refused < 20) {
    std::optional<wire::Envelope> reply =
        ReadUntil(viewer, &d, [](const wire::Envelope& e) { return e.has_history(); });
    ASSERT_TRUE(reply);
    if (reply->history().error().empty()) {
      ++answered;
    } else {
      EXPECT_NE(reply->history().error().find("one history request a second"), std::string::npos)
          << reply->history().error();
      ++refused;
    }
  }
  EXPECT_EQ(answered, 4) << "a person's few at once";
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  Send(viewer, HistoryRequest());
  std::optional<wire::Envelope> later =
      ReadUntil(viewer, &d, [](const wire::Envelope& e) { return e.has_history(); });
  ASSERT_TRUE(later);
  EXPECT_TRUE(later->history().error().empty()) << later->history().error();
  ExpectServing(viewer, &d);
  StopServer();
}

// Any of a credential's connections asking the history counts: reconnecting
// to ask again is no way round the one a second.
TEST_F(ServerAttacks, ACredentialAskingTheHistoryFromManyConnectionsIsAnsweredOnceASecond) {
  testing::ScratchDir history_dir;
  Result<std::unique_ptr<HistoryStore>> history = HistoryStore::Open(history_dir.path());
  ASSERT_TRUE(history) << history.error().message;
  asio::ip::tcp::socket first = FamilyViewerOfAServerWith(history->get());
  asio::ip::tcp::socket second = Connect();
  Write(second, ViewerHello(family_token_));
  const auto asked = [](asio::ip::tcp::socket& viewer, FrameDecoder* d) {
    Send(viewer, HistoryRequest());
    std::optional<wire::Envelope> reply =
        ReadUntil(viewer, d, [](const wire::Envelope& e) { return e.has_history(); });
    return reply ? reply->history().error() : std::string("no reply");
  };
  FrameDecoder d1, d2, d3;
  for (int i = 0; i < 4; ++i) EXPECT_EQ(asked(first, &d1), "") << i;
  EXPECT_NE(asked(second, &d2).find("one history request a second"), std::string::npos);
  // A clinic credential is another's.
  asio::ip::tcp::socket nurse = Connect();
  Write(nurse, ViewerHello());
  EXPECT_EQ(asked(nurse, &d3), "");
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  EXPECT_EQ(asked(second, &d2), "");
  StopServer();
}

// A recording is played a frame at a time from its file: each of its frames
// once, in order, and a damaged one ends the replay naming its line.
TEST_F(ServerAttacks, ARecordingIsReplayedFromItsFileAndADamagedFrameIsNamed) {
  testing::ScratchDir history_dir;
  Result<std::unique_ptr<HistoryStore>> history = HistoryStore::Open(history_dir.path());
  ASSERT_TRUE(history) << history.error().message;
  const int64_t id = RecordingOf(**history, 40);
  asio::ip::tcp::socket viewer = FamilyViewerOfAServerWith(history->get());
  FrameDecoder d;
  Send(viewer, ReplayRequest(id));
  std::vector<double> xs;
  for (const wire::Envelope& e : UntilReplayEnds(viewer, &d)) {
    if (e.has_replay_status()) {
      EXPECT_EQ(e.replay_status().error(), "");
    }
    if (e.has_pose()) xs.push_back(e.pose().root_position().x() / db_->db.mapping.metres_per_unit);
  }
  ASSERT_EQ(xs.size(), 40u);
  for (size_t f = 0; f < xs.size(); ++f) EXPECT_NEAR(xs[f], double(f), 1e-3) << f;

  // Frame 25 damaged since it was written.
  const std::filesystem::path file =
      scratch_.path() / "ward-3" / "20260101T000000Z-7" / "poses.bvh";
  std::string text = *ReadFile(file);
  size_t at = text.find("Frame Time:");
  for (int f = 0; f <= 25; ++f) at = text.find('\n', at) + 1;
  text.replace(at, 1, "#");
  ASSERT_TRUE(WriteFileAtomically(file, text).ok());
  asio::ip::tcp::socket again = Connect();
  Write(again, ViewerHello(family_token_));
  FrameDecoder d2;
  Send(again, ReplayRequest(id));
  const std::vector<wire::Envelope> got = UntilReplayEnds(again, &d2);
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(std::count_if(got.begin(), got.end(), [](const auto& e) { return e.has_pose(); }), 25);
  const std::string why = got.back().replay_status().error();
  EXPECT_NE(why.find("poses.bvh:"), std::string::npos) << why;
  EXPECT_NE(why.find("is not a number"), std::string::npos) << why;
  // A take still being recorded has no poses.bvh yet: it is said so.
  Result<int64_t> live =
      (*history)->BeginRecording("ward-3", 8, scratch_.path() / "ward-3" / "x", 3);
  ASSERT_TRUE(live);
  asio::ip::tcp::socket third = Connect();
  Write(third, ViewerHello(family_token_));
  FrameDecoder d3;
  Send(third, ReplayRequest(*live));
  std::optional<wire::Envelope> refused =
      ReadUntil(third, &d3, [](const wire::Envelope& e) { return e.has_replay_status(); });
  ASSERT_TRUE(refused);
  EXPECT_NE(refused->replay_status().error().find("is still being recorded"), std::string::npos)
      << refused->replay_status().error();
  ExpectServing(again, &d2);
  StopServer();
}

// Opening a recording reads all of its file (an hour's is 250 MB): that is
// done off the io thread, which serves every patient meanwhile.
TEST_F(ServerAttacks, ARecordingIsOpenedForReplayOffTheIoThread) {
  testing::ScratchDir history_dir;
  Result<std::unique_ptr<HistoryStore>> history = HistoryStore::Open(history_dir.path());
  ASSERT_TRUE(history) << history.error().message;
  const int64_t id = RecordingOf(**history, 10);
  // A file whose opening waits until the test lets it: a named pipe.
  const std::filesystem::path file =
      scratch_.path() / "ward-3" / "20260101T000000Z-7" / "poses.bvh";
  std::filesystem::remove(file);
  ASSERT_EQ(mkfifo(file.c_str(), 0600), 0) << std::strerror(errno);
  asio::ip::tcp::socket viewer = FamilyViewerOfAServerWith(history->get());
  FrameDecoder d;
  Send(viewer, ReplayRequest(id));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ExpectServing(viewer, &d);  // while the replay's file is still being opened
  asio::ip::tcp::socket nurse = Connect();
  Write(nurse, ViewerHello());
  FrameDecoder nd;
  ExpectServing(nurse, &nd);
  // Let it open: a pipe is no recording. (Not blocking: were no one reading
  // it, the test would fail, not hang.)
  int writer = -1;
  for (int i = 0; i < 500 && writer < 0; ++i) {
    writer = open(file.c_str(), O_WRONLY | O_NONBLOCK);
    if (writer < 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_GE(writer, 0) << "the replay's file was never opened: " << std::strerror(errno);
  close(writer);
  std::optional<wire::Envelope> status =
      ReadUntil(viewer, &d, [](const wire::Envelope& e) { return e.has_replay_status(); });
  ASSERT_TRUE(status);
  const std::string why = status->replay_status().error();
  EXPECT_NE(why.find("ward-3/20260101T000000Z-7/poses.bvh"), std::string::npos) << why;
  EXPECT_EQ(why.find(scratch_.path().string()), std::string::npos)
      << "where the server keeps its data is told: " << why;
  StopServer();
}

}  // namespace
}  // namespace posewatch
