#include "server/cluster/jetstream_samples.h"

#include <nats/nats.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>
#include <optional>
#include <thread>

#include <gtest/gtest.h>

#include "tests/support/loopback_link.h"
#include "tests/support/nats_server.h"
#include "tests/support/recorded_intake.h"
#include "tests/support/sample_batches.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

using testing::Chest;

const SiteMask kChestOnly = SiteMask().set(static_cast<int>(SensorSite::kChest));
constexpr int kChest = static_cast<int>(SensorSite::kChest);

// What the stream holds on SUBJECT, read with the NATS library itself.
struct StreamContents {
  std::vector<wire::SampleBatch> batches;
  std::vector<std::map<std::string, std::string>> headers;  // pw-* headers, by batch
};

StreamContents Read(const std::string& url, const std::string& subject) {
  StreamContents got;
  natsConnection* nc = nullptr;
  jsCtx* js = nullptr;
  jsStreamInfo* info = nullptr;
  EXPECT_EQ(natsConnection_ConnectTo(&nc, url.c_str()), NATS_OK);
  EXPECT_EQ(natsConnection_JetStream(&js, nc, nullptr), NATS_OK);
  EXPECT_EQ(js_GetStreamInfo(&info, js, "PW_SAMPLES", nullptr, nullptr), NATS_OK);
  for (uint64_t seq = info ? info->State.FirstSeq : 1; info && seq <= info->State.LastSeq; ++seq) {
    natsMsg* msg = nullptr;
    if (js_GetMsg(&msg, js, "PW_SAMPLES", seq, nullptr, nullptr) != NATS_OK) continue;
    if (subject == natsMsg_GetSubject(msg)) {
      got.batches.emplace_back().ParseFromArray(natsMsg_GetData(msg), natsMsg_GetDataLength(msg));
      auto& h = got.headers.emplace_back();
      for (const char* key : {JetStreamSamples::kRunHeader, JetStreamSamples::kFromHeader}) {
        const char* value = nullptr;
        if (natsMsgHeader_Get(msg, key, &value) == NATS_OK) h[key] = value;
      }
    }
    natsMsg_Destroy(msg);
  }
  jsStreamInfo_Destroy(info);
  jsCtx_Destroy(js);
  natsConnection_Destroy(nc);
  return got;
}

// A replica's Run() that keeps what it takes in *TAKEN, or (none) drops it.
std::function<bool(wire::SampleBatch&)> Keep(std::vector<wire::SampleBatch>* taken = nullptr) {
  return [taken](wire::SampleBatch& b) {
    if (taken) taken->push_back(b);
    return true;
  };
}

// Positions with the chest at SEQUENCE.
SitePositions ChestAt(uint64_t sequence) {
  SitePositions p{};
  p[kChest] = sequence;
  return p;
}

// Every chest sequence in BATCHES, with how many times it is there.
std::map<uint64_t, int> Sequences(const std::vector<wire::SampleBatch>& batches) {
  std::map<uint64_t, int> seen;
  for (const wire::SampleBatch& b : batches) {
    for (const wire::SensorSample& s : b.samples()) ++seen[s.sequence()];
  }
  return seen;
}

class JetStreamSamplesTest : public ::testing::Test {
 protected:
  JetStreamSamplesTest() : nats_(scratch_.path() / "nats") {
    options_.publish_timeout_seconds = 0.5;
  }
  void SetUp() override { ASSERT_TRUE(nats_.Start()); }
  std::unique_ptr<JetStreamSamples> Connect() {
    Result<std::unique_ptr<NatsConnection>> nc = NatsConnection::Connect({nats_.url()});
    EXPECT_TRUE(nc) << nc.error().message;
    if (!nc) return nullptr;
    connection_ = std::move(*nc);
    Result<std::unique_ptr<JetStreamSamples>> js = JetStreamSamples::Create(*connection_, options_);
    EXPECT_TRUE(js) << js.error().message;
    return js ? std::move(*js) : nullptr;
  }
  std::unique_ptr<SampleReplica> Open(JetStreamSamples& js, const std::string& session) {
    Result<std::unique_ptr<SampleReplica>> r = js.Open(session, [this] { ++changes_; });
    EXPECT_TRUE(r) << r.error().message;
    return r ? std::move(*r) : nullptr;
  }
  // Waits, 5 s at most, until REPLICA holds every batch up to N, or fails one.
  static void AwaitHeld(SampleReplica& replica, uint64_t n) {
    for (int i = 0; i < 500; ++i) {
      Result<uint64_t> held = replica.Held();
      if (!held || *held >= n) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  // The stream and SESSION's replica on it, kept by the test; null on failure.
  SampleReplica* OpenReplica(const std::string& session) {
    stream_ = Connect();
    if (stream_) replica_ = Open(*stream_, session);
    return replica_.get();
  }

  testing::ScratchDir scratch_;
  testing::NatsServer nats_;
  std::unique_ptr<NatsConnection> connection_;  // outlives what Connect makes on it
  std::unique_ptr<JetStreamSamples> stream_;    // OpenReplica's, then its replica
  std::unique_ptr<SampleReplica> replica_;
  JetStreamOptions options_;
  std::atomic<int> changes_{0};
};

TEST_F(JetStreamSamplesTest, ABatchIsHeldWithItsRunAndWhatTheRunHolds) {
  auto js = Connect();
  ASSERT_TRUE(js);
  auto replica = Open(*js, "ward.3");  // a dot: not a subject's separator
  ASSERT_TRUE(replica);
  EXPECT_EQ(replica->Publish(42, Chest(1, 20), ChestAt(0)), 1u);
  EXPECT_EQ(replica->Publish(42, Chest(21, 30), ChestAt(20)), 2u);
  AwaitHeld(*replica, 2);
  Result<uint64_t> n = replica->Held();
  ASSERT_TRUE(n) << n.error().message;
  EXPECT_EQ(*n, 2u);
  EXPECT_GE(changes_.load(), 2);
  std::vector<wire::SampleBatch> taken;
  Result<ReplicatedRun> run = replica->Run(42, Keep(&taken));
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_EQ(run->held[kChest], 50u);
  EXPECT_EQ(run->batches, 2u);
  ASSERT_EQ(taken.size(), 2u);
  EXPECT_EQ(taken[1].SerializeAsString(), Chest(21, 30).SerializeAsString());
  EXPECT_EQ(replica->Run(7, Keep())->batches, 0u);  // another run: nothing of it

  EXPECT_EQ(JetStreamSamples::Subject("ward.3", 42), "pw.samples.ward~3.42");
  const StreamContents got = Read(nats_.url(), "pw.samples.ward~3.42");
  ASSERT_EQ(got.batches.size(), 2u);
  EXPECT_EQ(got.batches[1].SerializeAsString(), Chest(21, 30).SerializeAsString());
  EXPECT_EQ(got.headers[1].at("pw-run"), "42");
  EXPECT_EQ(got.headers[1].at("pw-from"), std::to_string(kChest) + ":20");
  // Another session's replica is its own subject; the same session twice is refused.
  EXPECT_TRUE(Open(*js, "ward-4"));
  EXPECT_FALSE(js->Open("ward.3", [] {}));
}

TEST_F(JetStreamSamplesTest, TheSameBatchTwiceIsKeptOnceAndAResendSplitOtherwiseToo) {
  SampleReplica* replica = OpenReplica("ward-3");
  ASSERT_TRUE(replica);
  replica->Publish(42, Chest(1, 20), ChestAt(0));
  AwaitHeld(*replica, 1);
  // A server that died before it was told, and sends it again after its restart.
  replica->Publish(42, Chest(1, 20), ChestAt(0));
  // The node's resend split otherwise is kept: it holds samples the first does not.
  replica->Publish(42, Chest(1, 30), ChestAt(0));
  AwaitHeld(*replica, 3);
  EXPECT_EQ(*replica->Held(), 3u);
  EXPECT_EQ(Read(nats_.url(), "pw.samples.ward-3.42").batches.size(), 2u);
  EXPECT_EQ(replica->Run(42, Keep())->held[kChest], 30u);
}

TEST_F(JetStreamSamplesTest, ARunIsHeldUpToItsFirstGapUntilTheGapIsFilled) {
  SampleReplica* replica = OpenReplica("ward-3");
  ASSERT_TRUE(replica);
  // Batch 21-40 was lost (a publish that failed while the next one was taken).
  replica->Publish(42, Chest(1, 20), ChestAt(0));
  replica->Publish(42, Chest(41, 20), ChestAt(40));
  AwaitHeld(*replica, 2);
  Result<ReplicatedRun> run = replica->Run(42, Keep());
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_EQ(run->held[kChest], 20u);
  EXPECT_EQ(run->batches, 1u);
  EXPECT_EQ(run->after_gap, 1u);
  // A reader that has what it needs stops the read.
  int handed = 0;
  EXPECT_FALSE(replica->Run(42, [&](wire::SampleBatch&) { return ++handed < 1; }));
  EXPECT_EQ(handed, 1);
  // The lost batch sent again, after those that followed it: the gap is
  // filled, and what waited for it is taken after it.
  replica->Publish(42, Chest(21, 20), ChestAt(20));
  AwaitHeld(*replica, 3);
  std::vector<wire::SampleBatch> taken;
  run = replica->Run(42, Keep(&taken));
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_EQ(run->held[kChest], 60u);
  EXPECT_EQ(run->batches, 3u);
  EXPECT_EQ(run->after_gap, 0u);
  ASSERT_EQ(taken.size(), 3u);
  EXPECT_EQ(taken[0].samples(0).sequence(), 1u);
  EXPECT_EQ(taken[1].samples(0).sequence(), 21u);
  EXPECT_EQ(taken[2].samples(0).sequence(), 41u);
  // Its first batch lost: nothing of the run is held.
  replica->Publish(7, Chest(41, 20), ChestAt(40));
  AwaitHeld(*replica, 4);
  EXPECT_EQ(replica->Run(7, Keep())->held[kChest], 0u);
  EXPECT_EQ(replica->Run(7, Keep())->after_gap, 1u);
}

TEST_F(JetStreamSamplesTest, WhatARunHoldsIsItsSamplesNotWhatAMessageClaims) {
  SampleReplica* replica = OpenReplica("ward-3");
  ASSERT_TRUE(replica);
  replica->Publish(42, Chest(1, 20), ChestAt(0));
  AwaitHeld(*replica, 1);
  // Other writers of the stream: a message that is no batch, one with no
  // pw-from, one with a site out of range.
  natsConnection* nc = nullptr;
  jsCtx* raw = nullptr;
  ASSERT_EQ(natsConnection_ConnectTo(&nc, nats_.url().c_str()), NATS_OK);
  ASSERT_EQ(natsConnection_JetStream(&raw, nc, nullptr), NATS_OK);
  wire::SampleBatch far = Chest(21, 1);
  far.mutable_samples(0)->set_site(99);
  const std::string far_data = far.SerializeAsString(), chest = Chest(21, 5).SerializeAsString();
  const std::pair<std::string, bool> others[] = {
      {"\xff\xff not a batch", true}, {chest, false}, {far_data, true}};
  for (const auto& [data, with_from] : others) {
    natsMsg* msg = nullptr;
    ASSERT_EQ(natsMsg_Create(&msg, "pw.samples.ward-3.42", nullptr, data.data(),
                             static_cast<int>(data.size())),
              NATS_OK);
    if (with_from) natsMsgHeader_Set(msg, JetStreamSamples::kFromHeader, "0:20");
    ASSERT_EQ(js_PublishMsg(nullptr, raw, msg, nullptr, nullptr), NATS_OK);
    natsMsg_Destroy(msg);
  }
  jsCtx_Destroy(raw);
  natsConnection_Destroy(nc);
  Result<ReplicatedRun> run = replica->Run(42, Keep());
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_EQ(run->held[kChest], 20u);
  EXPECT_EQ(run->batches, 1u);
  EXPECT_EQ(run->unusable, 3u);
}

TEST_F(JetStreamSamplesTest, NoServerIsAnErrorNamingItsUrl) {
  nats_.Kill(SIGKILL);
  Result<std::unique_ptr<NatsConnection>> nc = NatsConnection::Connect({nats_.url()});
  ASSERT_FALSE(nc);
  EXPECT_NE(nc.error().message.find(nats_.url()), std::string::npos) << nc.error().message;
}

TEST_F(JetStreamSamplesTest, AStreamThatDoesNotAnswerFailsThePublish) {
  SampleReplica* replica = OpenReplica("ward-3");
  ASSERT_TRUE(replica);
  nats_.Freeze();
  replica->Publish(42, Chest(1, 20), ChestAt(0));
  for (int i = 0; i < 500 && replica->Held(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_FALSE(replica->Held()) << "no failure within 5 s of a 0.5 s publish timeout";
  EXPECT_NE(replica->Held().error().message.find("ward-3"), std::string::npos)
      << replica->Held().error().message;
  // Forgotten, it counts no more: what is sent again is what counts.
  replica->Forget();
  nats_.Thaw();
  ASSERT_TRUE(replica->Held());
  replica->Publish(42, Chest(1, 20), ChestAt(0));
  AwaitHeld(*replica, 2);
  EXPECT_EQ(*replica->Held(), 2u);
}

TEST_F(JetStreamSamplesTest, AServerAskingForOtherSettingsIsRefusedAndChangesNothing) {
  auto js = Connect();
  ASSERT_TRUE(js);
  JetStreamOptions other = options_;
  other.max_age_days = 1;
  Result<std::unique_ptr<JetStreamSamples>> refused = JetStreamSamples::Create(*connection_, other);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("--nats-replicas"), std::string::npos)
      << refused.error().message;
}

// The capture intake with the stream as its replica, as posewatch-server --nats runs it.
class JetStreamIntakeTest : public JetStreamSamplesTest {
 protected:
  JetStreamIntakeTest() {
    session_.data_dir = scratch_.path() / "data";
    session_.sync_interval_seconds = 0.05;  // the tests wait longer than this for a sync
  }
  std::unique_ptr<CaptureIntake> MakeIntake() {
    return std::make_unique<CaptureIntake>(io_, "ward-3", db_, session_, out_,
                                           [](const std::string&) {});
  }
  static uint64_t Held(const wire::Ack& ack) {
    for (const wire::StreamPosition& p : ack.received()) {
      if (p.site() == static_cast<uint32_t>(kChest)) return p.sequence();
    }
    return 0;
  }
  static uint64_t Held(const wire::Welcome& w) {
    wire::Ack a;
    *a.mutable_received() = w.received();
    return Held(a);
  }
  static uint64_t Acked(const testing::LoopbackLink& node) {
    uint64_t held = 0;
    for (const wire::Envelope& e : node.got) {
      if (e.has_ack()) held = std::max(held, Held(e.ack()));
    }
    return held;
  }

  // A take under way with the stream as the replica: its first 20 samples acknowledged.
  void StartTake() {
    js_ = Connect();
    ASSERT_TRUE(js_);
    session_.replicas = js_.get();
    intake_ = MakeIntake();
    node_.emplace(io_);
    intake_->AttachCapture(node_->server_end, 42, "laptop", kChestOnly);
    intake_->OnSamples(node_->server_end.get(), Chest(1, 20));
    ASSERT_TRUE(testing::RunUntil(io_, [&] { return Acked(*node_) == 20; }));
  }

  // The take's capture log holds samples 1 to COUNT, each once.
  void ExpectEachOnceInTheLog(uint64_t count) {
    std::vector<std::filesystem::path> logs;
    for (const auto& e : std::filesystem::directory_iterator(session_.data_dir / "ward-3")) {
      logs.push_back(e.path() / "capture.pwlog");
    }
    ASSERT_EQ(logs.size(), 1u) << "one take";
    Result<SampleLog> log = ReadSampleLog(logs[0]);
    ASSERT_TRUE(log) << log.error().message;
    const std::map<uint64_t, int> seen = Sequences(log->batches);
    EXPECT_EQ(seen.size(), count);
    for (const auto& [sequence, times] : seen) EXPECT_EQ(times, 1) << "sequence " << sequence;
  }

  asio::io_context io_;
  MotionDatabase db_;
  SessionOptions session_;
  testing::RecordedIntake out_;
  std::unique_ptr<JetStreamSamples> js_;  // StartTake's
  std::unique_ptr<CaptureIntake> intake_;
  std::optional<testing::LoopbackLink> node_;
};

TEST_F(JetStreamIntakeTest, ANodeIsAcknowledgedOnlyOnceTheStreamHoldsItsSamples) {
  ASSERT_NO_FATAL_FAILURE(StartTake());
  CaptureIntake* intake = intake_.get();
  testing::LoopbackLink& node = *node_;
  // A stream that is slow to answer: logged and synced here, but not acknowledged.
  nats_.Freeze();
  intake->OnSamples(node.server_end.get(), Chest(21, 20));
  io_.run_for(std::chrono::milliseconds(250));
  EXPECT_EQ(Acked(node), 20u);
  nats_.Thaw();
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return Acked(node) == 40; }));
  EXPECT_EQ(Sequences(Read(nats_.url(), "pw.samples.ward-3.42").batches).size(), 40u);
}

TEST_F(JetStreamIntakeTest, AStreamLostMidTakeRefusesTheNodeAndNothingIsLost) {
  ASSERT_NO_FATAL_FAILURE(StartTake());
  CaptureIntake* intake = intake_.get();
  testing::LoopbackLink& node = *node_;
  nats_.Kill(SIGKILL);
  intake->OnSamples(node.server_end.get(), Chest(21, 20));
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return node.peer_closed; }));
  EXPECT_EQ(node.got.back().error().code(), wire::ERROR_STORAGE);
  EXPECT_EQ(out_.Alerted("recording_failed"), 1);
  EXPECT_EQ(Acked(node), 20u);
  // NATS is back on its store; the node reconnects and sends what it still holds.
  ASSERT_TRUE(nats_.Start());
  std::optional<testing::LoopbackLink> again;
  bool acked = false;
  for (int attempt = 0; attempt < 20 && !acked; ++attempt) {
    // Refused until the library has reconnected: the node tries again, as it does.
    again.emplace(io_);
    EXPECT_EQ(Held(intake->AttachCapture(again->server_end, 42, "laptop", kChestOnly)), 20u);
    intake->OnSamples(again->server_end.get(), Chest(21, 20));
    acked = testing::RunUntil(io_, [&] { return Acked(*again) == 40 || again->peer_closed; }) &&
            Acked(*again) == 40;
  }
  ASSERT_TRUE(acked);
  EXPECT_EQ(out_.Alerted("recording_resumed"), 1);
  // Every sample in the stream, and each once.
  const std::map<uint64_t, int> seen = Sequences(Read(nats_.url(), "pw.samples.ward-3.42").batches);
  EXPECT_EQ(seen.size(), 40u);
  for (const auto& [sequence, times] : seen) EXPECT_EQ(times, 1) << "sequence " << sequence;
  // And in the capture log, which had them before the stream failed: each once too.
  ExpectEachOnceInTheLog(40);
}

TEST_F(JetStreamIntakeTest, ARestartedServerGivesTheStreamWhatOnlyItsLogHolds) {
  {
    // A server without the stream (or one that died before the stream had these).
    auto intake = MakeIntake();
    testing::LoopbackLink node(io_);
    intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
    intake->OnSamples(node.server_end.get(), Chest(1, 20));
    intake->OnSamples(node.server_end.get(), Chest(21, 20));
    ASSERT_TRUE(testing::RunUntil(io_, [&] { return Acked(node) == 40; }));
  }
  auto js = Connect();
  ASSERT_TRUE(js);
  session_.replicas = js.get();
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  // Acknowledged once the stream holds them too: in the welcome if it is
  // that quick, else after it (the node sends them again meanwhile).
  const uint64_t welcomed = Held(intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly));
  EXPECT_TRUE(welcomed == 0 || welcomed == 40) << welcomed;
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return std::max(welcomed, Acked(node)) == 40; }));
  const std::map<uint64_t, int> seen = Sequences(Read(nats_.url(), "pw.samples.ward-3.42").batches);
  EXPECT_EQ(seen.size(), 40u);
  // Restarted again: the stream has them all, nothing is sent twice.
  intake.reset();
  intake = MakeIntake();
  testing::LoopbackLink later(io_);
  EXPECT_EQ(Held(intake->AttachCapture(later.server_end, 42, "laptop", kChestOnly)), 40u);
  EXPECT_EQ(Read(nats_.url(), "pw.samples.ward-3.42").batches.size(), 2u);
}

TEST_F(JetStreamIntakeTest, AnotherServerCarriesTheRunOnFromTheStream) {
  auto js = Connect();
  ASSERT_TRUE(js);
  session_.replicas = js.get();
  {
    // Server A stores 40 samples, then its machine is gone with its disk.
    session_.data_dir = scratch_.path() / "server-a";
    auto intake = MakeIntake();
    testing::LoopbackLink node(io_);
    intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
    intake->OnSamples(node.server_end.get(), Chest(1, 20));
    intake->OnSamples(node.server_end.get(), Chest(21, 20));
    ASSERT_TRUE(testing::RunUntil(io_, [&] { return Acked(node) == 40; }));
  }
  std::filesystem::remove_all(scratch_.path() / "server-a");
  out_ = {};
  session_.data_dir = scratch_.path() / "server-b";
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  // B knows the run from the stream: what A acknowledged is not asked for again.
  EXPECT_EQ(Held(intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly)), 40u);
  ASSERT_EQ(out_.starts.size(), 1u);
  // The take goes on from A's samples: rebuilt, not reported again.
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return out_.frames.size() > 30u; }));
  for (const auto& [frame, live] : out_.frames) EXPECT_FALSE(live);
  const std::filesystem::path take = out_.starts[0].bvh_path.parent_path();
  EXPECT_EQ(take.parent_path().parent_path(), scratch_.path() / "server-b");
  intake->OnSamples(node.server_end.get(), Chest(41, 20));
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return Acked(node) == 60; }));
  EXPECT_TRUE(out_.frames.back().second);
  // B's recording holds the whole take, each sample once; so does the stream.
  Result<SampleLog> log = ReadSampleLog(take / "capture.pwlog");
  ASSERT_TRUE(log) << log.error().message;
  const std::map<uint64_t, int> logged = Sequences(log->batches);
  const std::map<uint64_t, int> streamed =
      Sequences(Read(nats_.url(), "pw.samples.ward-3.42").batches);
  EXPECT_EQ(logged.size(), 60u);
  EXPECT_EQ(streamed.size(), 60u);
  for (const auto& [sequence, times] : logged) EXPECT_EQ(times, 1) << "sequence " << sequence;
  for (const auto& [sequence, times] : streamed) EXPECT_EQ(times, 1) << "sequence " << sequence;
}

TEST_F(JetStreamIntakeTest, ARunBackFromAnotherServerGoesOnAfterWhatThatServerStored) {
  auto js = Connect();
  ASSERT_TRUE(js);
  session_.replicas = js.get();
  const std::filesystem::path a = scratch_.path() / "server-a", b = scratch_.path() / "server-b";
  for (const auto& [dir, first] : {std::pair{a, 1}, std::pair{b, 21}}) {
    // A takes samples 1-20; its node moves to B, which takes 21-40.
    session_.data_dir = dir;
    auto intake = MakeIntake();
    testing::LoopbackLink node(io_);
    intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
    intake->OnSamples(node.server_end.get(), Chest(first, 20));
    ASSERT_TRUE(testing::RunUntil(io_, [&] { return Acked(node) == 40u - 20 * (first == 1); }));
  }
  // Back at A: the node is not asked again for 21-40 (B has them), and the clinic is told.
  out_ = {};
  session_.data_dir = a;
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  EXPECT_EQ(Held(intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly)), 40u);
  ASSERT_EQ(out_.Alerted("recording_damaged"), 1);
  EXPECT_NE(out_.alerts[0].message.find("chest 21-40"), std::string::npos)
      << out_.alerts[0].message;
  intake->OnSamples(node.server_end.get(), Chest(41, 20));
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return Acked(node) == 60; }));
}

// NATS out of room for the stream (the limit of its store, as on a full
// disk): the publish is refused, which is a storage failure like any other,
// never a silent drop.
TEST_F(JetStreamIntakeTest, AStreamWithoutRoomRefusesTheNodeAndAcknowledgesOnlyWhatItHolds) {
  const std::filesystem::path dir = scratch_.path() / "small";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "nats.conf") << "jetstream { max_file_store: 65536 }\n";
  testing::NatsServer small(dir, {"-c", (dir / "nats.conf").string()});
  ASSERT_TRUE(small.Start());
  Result<std::unique_ptr<NatsConnection>> nc = NatsConnection::Connect({small.url()});
  ASSERT_TRUE(nc) << nc.error().message;
  connection_ = std::move(*nc);
  Result<std::unique_ptr<JetStreamSamples>> js = JetStreamSamples::Create(*connection_, {});
  ASSERT_TRUE(js) << js.error().message;
  js_ = std::move(*js);
  session_.replicas = js_.get();
  intake_ = MakeIntake();
  testing::LoopbackLink node(io_);
  intake_->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  uint64_t sent = 0;
  while (!node.peer_closed && sent < 20000) {
    intake_->OnSamples(node.server_end.get(), Chest(sent + 1, 20));
    sent += 20;
    io_.run_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return node.peer_closed; })) << "never full";
  ASSERT_TRUE(node.got.back().has_error());
  EXPECT_EQ(node.got.back().error().code(), wire::ERROR_STORAGE);
  EXPECT_NE(node.got.back().error().message().find("insufficient resources"), std::string::npos)
      << node.got.back().error().message();
  EXPECT_EQ(out_.Alerted("recording_failed"), 1);
  const std::map<uint64_t, int> held = Sequences(Read(small.url(), "pw.samples.ward-3.42").batches);
  ASSERT_FALSE(held.empty());
  EXPECT_LT(held.size(), sent) << "it was full";
  // Every sample acknowledged is in the stream.
  for (uint64_t s = 1; s <= Acked(node); ++s) EXPECT_EQ(held.count(s), 1u) << "sample " << s;
}

// The stream replicated three times on a 3-node NATS cluster: the node the
// server is connected to dies mid-take, and nothing is lost.
class JetStreamClusterTest : public JetStreamIntakeTest {
 protected:
  JetStreamClusterTest() : cluster_(scratch_.path() / "cluster") {}
  void SetUp() override { ASSERT_TRUE(cluster_.Start()); }
  testing::NatsCluster cluster_;
};

TEST_F(JetStreamClusterTest, ANatsNodeLostMidTakeLosesNothingOfAStreamReplicatedThrice) {
  Result<std::unique_ptr<NatsConnection>> nc = NatsConnection::Connect(cluster_.urls());
  ASSERT_TRUE(nc) << nc.error().message;
  connection_ = std::move(*nc);  // the fixture's: it outlives the intake, as in a server
  JetStreamOptions options;
  options.replicas = 3;
  options.publish_timeout_seconds = 2;
  // The cluster elects its JetStream leader first: until then no stream is made.
  Result<std::unique_ptr<JetStreamSamples>> js = Error{"not tried"};
  for (int i = 0; i < 100 && !js; ++i) {
    js = JetStreamSamples::Create(*connection_, options);
    if (!js) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(js) << js.error().message;
  js_ = std::move(*js);
  session_.replicas = js_.get();
  intake_ = MakeIntake();
  CaptureIntake* intake = intake_.get();
  std::optional<testing::LoopbackLink> node(std::in_place, io_);
  intake->AttachCapture(node->server_end, 42, "laptop", kChestOnly);
  intake->OnSamples(node->server_end.get(), Chest(1, 20));
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return Acked(*node) == 20; }));

  // The node this server is connected to dies.
  char url[256] = "";
  ASSERT_EQ(natsConnection_GetConnectedUrl(connection_->get(), url, sizeof url), NATS_OK);
  int dead = -1;
  for (int i = 0; i < 3; ++i) {
    if (cluster_.node(i).url() == url) dead = i;
  }
  ASSERT_GE(dead, 0) << url;
  cluster_.node(dead).Kill(SIGKILL);

  // The take goes on: the node sends on, and when refused comes back and
  // sends what was not acknowledged, as it does, until all 200 are.
  constexpr uint64_t kSamples = 200;
  uint64_t held = 20;
  std::string refusals;  // while the cluster elects a new leader: "no responders"
  for (int attempt = 0; attempt < 60 && held < kSamples; ++attempt) {
    if (attempt > 0) {
      // The node's back-off; meanwhile the cluster elects the stream's new leader.
      testing::RunUntil(io_,
                        [end = std::chrono::steady_clock::now() + std::chrono::milliseconds(250)] {
                          return std::chrono::steady_clock::now() >= end;
                        });
      if (!node->got.empty() && node->got.back().has_error()) {
        refusals += node->got.back().error().message() + "\n";
      }
      node.emplace(io_);
      held = Held(intake->AttachCapture(node->server_end, 42, "laptop", kChestOnly));
    }
    for (uint64_t first = held + 1; first <= kSamples; first += 20) {
      intake->OnSamples(
          node->server_end.get(),
          Chest(first, static_cast<int>(std::min<uint64_t>(20, kSamples + 1 - first))));
      io_.run_for(std::chrono::milliseconds(20));
    }
    testing::RunUntil(io_, [&] { return Acked(*node) == kSamples || node->peer_closed; });
    held = std::max(held, Acked(*node));
  }
  ASSERT_EQ(held, kSamples) << refusals;
  // What a surviving node's stream holds: every sample, each once.
  const std::map<uint64_t, int> seen =
      Sequences(Read(cluster_.node((dead + 1) % 3).url(), "pw.samples.ward-3.42").batches);
  EXPECT_EQ(seen.size(), kSamples);
  for (const auto& [sequence, times] : seen) EXPECT_EQ(times, 1) << "sequence " << sequence;
  ExpectEachOnceInTheLog(kSamples);
}

}  // namespace
}  // namespace posewatch
