#include "server/session/capture_intake.h"

#include <algorithm>
#include <future>
#include <optional>
#include <thread>

#include <gtest/gtest.h>

#include "common/util/file_io.h"
#include "tests/support/fake_replicas.h"
#include "tests/support/loopback_link.h"
#include "tests/support/recorded_intake.h"
#include "tests/support/sample_batches.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

using testing::Chest;
using testing::FakeReplicas;
using testing::RecordedIntake;

const SiteMask kChestOnly = SiteMask().set(static_cast<int>(SensorSite::kChest));

// An output that pauses the intake once KEEP frames wait, as the session's
// bounded queue does, until the test lets the pipeline catch up.
struct ThrottledOutput : RecordedIntake {
  CaptureIntake* intake = nullptr;
  size_t keep = 100, waiting = 0, most_waiting = 0;
  void PushFrame(const MergedFrame& frame, bool live) override {
    RecordedIntake::PushFrame(frame, live);
    most_waiting = std::max(most_waiting, ++waiting);
    if (waiting == keep + 1) intake->PauseReading();
  }
  void CatchUp() {
    waiting = 0;
    intake->ResumeReading();
  }
};

class CaptureIntakeTest : public ::testing::Test {
 protected:
  CaptureIntakeTest() {
    options_.data_dir = scratch_.path();
    options_.sync_interval_seconds = 0.05;  // the tests wait longer than this for a sync
  }
  std::unique_ptr<CaptureIntake> MakeIntake() { return MakeIntake(out_); }
  std::unique_ptr<CaptureIntake> MakeIntake(IntakeOutput& out) {
    return std::make_unique<CaptureIntake>(
        io_, "ward-3", db_, options_, out,
        [this](const std::string& line) { log_.push_back(line); });
  }
  // The newest acknowledgement the node was sent, or none.
  const wire::Ack* LastAck(const testing::LoopbackLink& node) const {
    for (auto it = node.got.rbegin(); it != node.got.rend(); ++it) {
      if (it->has_ack()) return &it->ack();
    }
    return nullptr;
  }
  static uint64_t Held(const wire::Ack& ack) {
    for (const wire::StreamPosition& p : ack.received()) {
      if (p.site() == static_cast<uint32_t>(SensorSite::kChest)) return p.sequence();
    }
    return 0;
  }
  static uint64_t Held(const wire::Welcome& w) {
    wire::Ack a;
    *a.mutable_received() = w.received();
    return Held(a);
  }
  // Sends BATCH as the node's, and waits for the acknowledgement of its last sample.
  void SendAndAwaitAck(CaptureIntake& intake, testing::LoopbackLink& node,
                       const wire::SampleBatch& batch) {
    intake.OnSamples(node.server_end.get(), batch);
    const uint64_t last = batch.samples(batch.samples_size() - 1).sequence();
    ASSERT_TRUE(testing::RunUntil(io_, [&] {
      const wire::Ack* a = LastAck(node);
      return a && Held(*a) >= last;
    }));
  }

  // A server started again after it was killed in a take of SAMPLES chest
  // samples of run 42, with throttled_ its pipeline.
  CaptureIntake& Restart(uint64_t samples) {
    LeaveUnfinishedTake(samples);
    restarted_ = MakeIntake(throttled_);
    throttled_.intake = restarted_.get();
    return *restarted_;
  }
  // Restart(10'000), and the node back, its take a piece into being rebuilt.
  CaptureIntake& MidRebuild(testing::LoopbackLink& node) {
    CaptureIntake& after = Restart(10'000);
    after.AttachCapture(node.server_end, 42, "laptop", kChestOnly);
    io_.run_for(std::chrono::milliseconds(100));
    EXPECT_LT(throttled_.frames.size(), 9'900u) << "rebuilt at once";
    return after;
  }
  void LeaveUnfinishedTake(uint64_t samples) {
    auto before = MakeIntake();
    testing::LoopbackLink node(io_, 1024);
    before->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
    for (uint64_t first = 1; first < samples; first += 100)
      before->OnSamples(node.server_end.get(), Chest(first, 100));
    ASSERT_TRUE(testing::RunUntil(io_, [&] {
      const wire::Ack* a = LastAck(node);
      return a && Held(*a) >= samples;
    }));
  }

  // INTAKE reads run 42 back and welcomes NODE with the stream's 200 samples
  // held, in one take whose log holds the stream's 2 batches.
  void ExpectTakenOver(CaptureIntake& intake, RecordedIntake& out, testing::LoopbackLink& node) {
    ASSERT_TRUE(testing::RunUntil(io_, [&] { return intake.ReadBack(42); }));
    EXPECT_EQ(Held(intake.AttachCapture(node.server_end, 42, "laptop", kChestOnly)), 200u);
    ASSERT_EQ(out.starts.size(), 1u);
    Result<SampleLog> log = ReadSampleLog(out.starts[0].bvh_path.parent_path() / "capture.pwlog");
    ASSERT_TRUE(log) << log.error().message;
    EXPECT_EQ(log->batches.size(), 2u);
  }

  // The session's folder holds no take, and nothing of a takeover cut short.
  void ExpectNoTake() {
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(scratch_.path() / "ward-3", ec))
      ADD_FAILURE() << e.path() << " is left";
  }

  asio::io_context io_;
  testing::ScratchDir scratch_;
  MotionDatabase db_;  // no default set: every node here says what it wears
  SessionOptions options_;
  RecordedIntake out_;
  std::vector<std::string> log_;
  ThrottledOutput throttled_;
  std::unique_ptr<CaptureIntake> restarted_;  // Restart's, gone before its output
};

TEST_F(CaptureIntakeTest, SamplesAreLoggedAcknowledgedOnceSyncedAndMergedIntoFrames) {
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  const wire::Welcome w = intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  EXPECT_EQ(Held(w), 0u);
  EXPECT_EQ(w.session_id(), "ward-3");
  SendAndAwaitAck(*intake, node, Chest(1, 50));
  ASSERT_EQ(out_.starts.size(), 1u);
  EXPECT_EQ(out_.starts[0].worn.sites, std::vector<SensorSite>{SensorSite::kChest});
  // What was acknowledged is in the take's capture log.
  const std::filesystem::path take = out_.starts[0].bvh_path.parent_path();
  Result<SampleLog> log = ReadSampleLog(take / "capture.pwlog");
  ASSERT_TRUE(log) << log.error().message;
  size_t logged = 0;
  for (const wire::SampleBatch& b : log->batches) logged += b.samples_size();
  EXPECT_EQ(logged, 50u);
  // The frames are the samples' ticks, in order, live.
  ASSERT_GT(out_.frames.size(), 40u);
  for (size_t i = 1; i < out_.frames.size(); ++i) {
    EXPECT_GT(out_.frames[i].first.host_time_us, out_.frames[i - 1].first.host_time_us);
    EXPECT_TRUE(out_.frames[i].second);
  }
  SessionCounters c;
  intake->AddCounters(&c);
  EXPECT_EQ(c.samples, 50u);
  EXPECT_EQ(c.batches, 1u);
  wire::SessionStatus status;
  intake->DescribeCapture(&status);
  EXPECT_TRUE(status.capture_connected());
  EXPECT_TRUE(intake->in_take());
}

TEST_F(CaptureIntakeTest, TheEndOfATakeIsAcknowledgedOnlyOnceItIsWritten) {
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  wire::SampleBatch last = Chest(1, 30);
  last.set_end_of_take(true);
  intake->OnSamples(node.server_end.get(), last);
  ASSERT_EQ(out_.ends.size(), 1u);
  EXPECT_EQ(out_.ends[0].first, 30);
  EXPECT_FALSE(intake->in_take());
  io_.run_for(std::chrono::milliseconds(100));
  for (const wire::Envelope& e : node.got) EXPECT_FALSE(e.ack().end_of_take());
  out_.ends[0].second();  // the pipeline has written it
  ASSERT_TRUE(
      testing::RunUntil(io_, [&] { return LastAck(node) && LastAck(node)->end_of_take(); }));
  EXPECT_EQ(Held(*LastAck(node)), 30u);
  wire::SessionStatus status;
  intake->DescribeCapture(&status);
  EXPECT_TRUE(status.take_ended());
}

// A node that ends its takes as fast as it starts them (each a folder, a
// log, a BVH and a history row) is refused a new take after a few, and the
// clinic is told once.
TEST_F(CaptureIntakeTest, ANodeEndingTakesAsFastAsItStartsThemIsRefusedAfterAFew) {
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  for (uint64_t i = 0; i < 20; ++i) {
    wire::SampleBatch b = Chest(1 + i * 5, 5);
    b.set_end_of_take(true);
    intake->OnSamples(node.server_end.get(), b);
  }
  EXPECT_EQ(out_.starts.size(), 20u);
  EXPECT_FALSE(node.peer_closed);
  intake->OnSamples(node.server_end.get(), Chest(101, 5));
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return node.peer_closed; }));
  EXPECT_EQ(node.got.back().error().code(), wire::ERROR_TOO_MANY);
  EXPECT_NE(node.got.back().error().message().find("takes are started too often"),
            std::string::npos);
  EXPECT_EQ(out_.starts.size(), 20u);
  EXPECT_EQ(out_.Alerted("capture_conflict"), 1);
  // Back at once, it is refused again, and not alerted again.
  testing::LoopbackLink again(io_);
  intake->AttachCapture(again.server_end, 43, "laptop", kChestOnly);
  intake->OnSamples(again.server_end.get(), Chest(1, 5));
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return again.peer_closed; }));
  EXPECT_EQ(out_.starts.size(), 20u);
  EXPECT_EQ(out_.Alerted("capture_conflict"), 1);
}

TEST_F(CaptureIntakeTest, AResendIsAcknowledgedAndAChangedOneIsAnImpostor) {
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  SendAndAwaitAck(*intake, node, Chest(1, 20));
  node.got.clear();  // the resend's own acknowledgement, not the first one's
  SendAndAwaitAck(*intake, node, Chest(1, 20));
  SessionCounters c;
  intake->AddCounters(&c);
  EXPECT_EQ(c.samples, 20u);
  EXPECT_EQ(c.duplicates, 20u);
  // The same numbers with other readings: refused, nothing of it stored.
  intake->OnSamples(node.server_end.get(), Chest(15, 10, 3.0f));
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return node.peer_closed; }));
  ASSERT_TRUE(node.got.back().has_error());
  EXPECT_EQ(node.got.back().error().code(), wire::ERROR_CONFLICT);
  EXPECT_EQ(out_.Alerted("capture_conflict"), 1);
  intake->AddCounters(&c);
  EXPECT_EQ(c.samples, 20u);
  EXPECT_EQ(c.refused, 10u);
}

TEST_F(CaptureIntakeTest, ARestartedServerCarriesTheTakeOnFromItsLog) {
  std::filesystem::path take;
  {
    auto before = MakeIntake();
    testing::LoopbackLink node(io_);
    before->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
    SendAndAwaitAck(*before, node, Chest(1, 50));
    take = out_.starts.at(0).bvh_path.parent_path();
    // Gone without ending the take, as a killed server is.
  }
  out_ = {};
  auto after = MakeIntake();
  testing::LoopbackLink node(io_);
  const wire::Welcome w = after->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  EXPECT_EQ(Held(w), 50u);  // nothing is asked for again
  ASSERT_EQ(out_.starts.size(), 1u);
  EXPECT_EQ(out_.starts[0].bvh_path.parent_path(), take);
  // Its frames are rebuilt for the BVH only.
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return out_.frames.size() > 40u; }));
  for (const auto& [frame, live] : out_.frames) EXPECT_FALSE(live);
  // The node goes on where it was; the take grows in the same log.
  out_.frames.clear();
  SendAndAwaitAck(*after, node, Chest(51, 20));
  EXPECT_FALSE(out_.frames.empty());
  for (const auto& [frame, live] : out_.frames) EXPECT_TRUE(live);
  EXPECT_EQ(out_.starts.size(), 1u);
}

// A long take resumed after a restart is rebuilt a piece at a time, as the
// pipeline keeps up, not queued whole: an hour would be 360,000 frames. The
// node's next samples follow the take's own frames.
TEST_F(CaptureIntakeTest, ALongResumedTakeIsRebuiltAsThePipelineKeepsUp) {
  CaptureIntake& after = Restart(20'000);
  ASSERT_FALSE(HasFatalFailure());
  ThrottledOutput& out = throttled_;
  testing::LoopbackLink node(io_);
  EXPECT_EQ(Held(after.AttachCapture(node.server_end, 42, "laptop", kChestOnly)), 20'000u);
  EXPECT_TRUE(node.server_end->paused()) << "the link is read before the take is rebuilt";
  io_.run_for(std::chrono::milliseconds(200));
  EXPECT_GT(out.frames.size(), 100u);
  EXPECT_LT(out.frames.size(), 2'500u) << "the take was queued whole";
  EXPECT_TRUE(node.server_end->paused());
  for (int i = 0; i < 100 && out.frames.size() < 19'900; ++i) {
    out.CatchUp();
    io_.run_for(std::chrono::milliseconds(5));
  }
  EXPECT_GE(out.frames.size(), 19'900u);
  EXPECT_LE(out.most_waiting, 100u + 2'000u) << "more than a piece past the queue's bound";
  // Read again once the pipeline has caught up with the last piece too.
  out.CatchUp();
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return !node.server_end->paused(); }));
  // The node goes on; its frames come after the take's.
  const size_t rebuilt = out.frames.size();
  after.OnSamples(node.server_end.get(), Chest(20'001, 20));
  ASSERT_GT(out.frames.size(), rebuilt);
  for (size_t f = 1; f < out.frames.size(); ++f) {
    ASSERT_GT(out.frames[f].first.host_time_us, out.frames[f - 1].first.host_time_us) << f;
    ASSERT_EQ(out.frames[f].second, f >= rebuilt) << f;
  }
}

// The link drops and the node comes back while the rebuilding waits for the
// pipeline: the session forgets its pause for the new link, and the
// rebuilding goes on, then the new link is read.
TEST_F(CaptureIntakeTest, ANodeBackWhileItsTakeIsRebuiltIsReadOnceItIs) {
  CaptureIntake& after = Restart(10'000);
  ASSERT_FALSE(HasFatalFailure());
  ThrottledOutput& out = throttled_;
  auto node = std::make_unique<testing::LoopbackLink>(io_);
  after.AttachCapture(node->server_end, 42, "laptop", kChestOnly);
  io_.run_for(std::chrono::milliseconds(100));
  const size_t first_piece = out.frames.size();
  ASSERT_LT(first_piece, 9'900u);
  // What the session adds to its lag, so that waiting too long is alerted.
  EXPECT_GE(after.RebuildingFor(), 0.1);
  after.DetachCapture(node->server_end.get());
  node = std::make_unique<testing::LoopbackLink>(io_);
  out.waiting = 0;  // as Session::ReadAfresh
  after.AttachCapture(node->server_end, 42, "laptop", kChestOnly);
  EXPECT_TRUE(node->server_end->paused());
  // The link is not read meanwhile, and that is no silence: heartbeats, no alert.
  options_.offline_alert_seconds = 0.05;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  after.Tick();
  EXPECT_EQ(out.Alerted("capture_offline"), 0);
  io_.run_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(std::any_of(node->got.begin(), node->got.end(),
                          [](const wire::Envelope& e) { return e.has_heartbeat(); }));
  EXPECT_GT(out.frames.size(), first_piece) << "the rebuilding stalled";
  for (int i = 0; i < 100 && node->server_end->paused(); ++i) {
    out.CatchUp();
    io_.run_for(std::chrono::milliseconds(5));
  }
  EXPECT_FALSE(node->server_end->paused()) << "the new link is never read";
  EXPECT_GE(out.frames.size(), 9'900u);
  EXPECT_EQ(after.RebuildingFor(), 0);
}

// A node back with another run, or other remotes, while its take is rebuilt
// would end that take, and have the rest of it rebuilt at once (on the io
// thread, and queued whole): it waits until the take is rebuilt.
TEST_F(CaptureIntakeTest, ANodeThatWouldEndTheTakeBeingRebuiltWaitsUntilItIs) {
  auto node = std::make_unique<testing::LoopbackLink>(io_);
  CaptureIntake& after = MidRebuild(*node);
  ASSERT_FALSE(HasFailure());
  ThrottledOutput& out = throttled_;
  after.DetachCapture(node->server_end.get());
  std::string why;
  EXPECT_FALSE(after.ReadBack(43, kChestOnly, &why));
  EXPECT_NE(why.find("rebuilding the reconstruction of the take of run 42"), std::string::npos)
      << why;
  SiteMask two = kChestOnly;
  two.set(static_cast<int>(SensorSite::kWaist));
  EXPECT_FALSE(after.ReadBack(42, two)) << "other remotes end the take too";
  EXPECT_TRUE(after.ReadBack(42, kChestOnly)) << "the run itself goes on after it";
  for (int i = 0; i < 200 && !after.ReadBack(43, kChestOnly); ++i) {
    out.CatchUp();
    io_.run_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(after.ReadBack(43, kChestOnly)) << "the rebuilding stalled";
  node = std::make_unique<testing::LoopbackLink>(io_);
  after.AttachCapture(node->server_end, 43, "laptop", kChestOnly);
  EXPECT_LE(out.most_waiting, 100u + 2'000u) << "the rest was queued whole";
  EXPECT_EQ(out.ends.size(), 1u);
  EXPECT_GE(out.frames.size(), 9'990u) << "the take ended before all of it was rebuilt";
}

// Given up while its take is rebuilt: the rebuild goes on without the node,
// a piece at a time, and the take ends once it is whole.
TEST_F(CaptureIntakeTest, GivenUpWhileItsTakeIsRebuiltTheTakeEndsOnceItIs) {
  testing::LoopbackLink node(io_);
  CaptureIntake& after = MidRebuild(node);
  ASSERT_FALSE(HasFailure());
  ThrottledOutput& out = throttled_;
  after.GiveUp("another server owns session ward-3 now");
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return node.peer_closed; }));
  EXPECT_TRUE(out.ends.empty()) << "ended before it was rebuilt";
  EXPECT_EQ(after.RebuildingFor(), 0) << "no node waits for it";
  EXPECT_LE(out.most_waiting, 100u + 2'000u) << "the rest was queued whole";
  // The pipeline keeps up: the link is gone, so nothing else keeps io_ running.
  EXPECT_TRUE(testing::RunUntil(io_, [&] {
    out.CatchUp();
    return !out.ends.empty();
  })) << "the rebuilding stalled";
  ASSERT_EQ(out.ends.size(), 1u);
  EXPECT_GE(out.frames.size(), 9'990u);
  EXPECT_FALSE(after.in_take());
}

// Stopped while a take is rebuilt: the rest is not rebuilt at once (a stop
// that takes minutes, the rest queued whole). The take is left as a crash
// leaves it, whole in its log, and the next start rebuilds it.
TEST_F(CaptureIntakeTest, StoppedWhileATakeIsRebuiltItIsLeftToTheNextStart) {
  testing::LoopbackLink node(io_);
  CaptureIntake& after = MidRebuild(node);
  ASSERT_FALSE(HasFailure());
  ThrottledOutput& out = throttled_;
  const std::filesystem::path take = out.starts.at(0).bvh_path.parent_path();
  EXPECT_FALSE(after.Close()) << "the take was ended: its rest rebuilt at once";
  EXPECT_TRUE(out.ends.empty());
  EXPECT_LE(out.most_waiting, 100u + 2'000u) << "the rest was queued whole";
  RecordedIntake next;
  auto again = MakeIntake(next);
  testing::LoopbackLink back(io_);
  EXPECT_EQ(Held(again->AttachCapture(back.server_end, 42, "laptop", kChestOnly)), 10'000u);
  ASSERT_EQ(next.starts.size(), 1u);
  EXPECT_EQ(next.starts[0].bvh_path.parent_path(), take) << "not carried on";
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return next.frames.size() >= 9'990u; }));
}

// A sample that comes while the take is still rebuilt (the link is paused,
// so only should one slip through) waits for all of the take's frames.
TEST_F(CaptureIntakeTest, ASampleWhileTheTakeIsRebuiltComesAfterAllOfIt) {
  CaptureIntake& after = Restart(5'000);
  ASSERT_FALSE(HasFatalFailure());
  ThrottledOutput& out = throttled_;
  testing::LoopbackLink node(io_);
  after.AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  io_.run_for(std::chrono::milliseconds(50));
  ASSERT_LT(out.frames.size(), 4'900u);
  after.OnSamples(node.server_end.get(), Chest(5'001, 20));
  ASSERT_GT(out.frames.size(), 4'900u);
  for (size_t f = 1; f < out.frames.size(); ++f)
    ASSERT_GT(out.frames[f].first.host_time_us, out.frames[f - 1].first.host_time_us) << f;
  EXPECT_TRUE(out.frames.back().second);
}

TEST_F(CaptureIntakeTest, AnotherRunOrAnotherSetOfRemotesIsAnotherTake) {
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  SendAndAwaitAck(*intake, node, Chest(1, 20));
  SiteMask two = kChestOnly;
  two.set(static_cast<int>(SensorSite::kWaist));
  intake->AttachCapture(node.server_end, 42, "laptop", two);
  EXPECT_EQ(out_.ends.size(), 1u);
  SendAndAwaitAck(*intake, node, Chest(21, 20));
  ASSERT_EQ(out_.starts.size(), 2u);
  EXPECT_EQ(out_.starts[1].worn.sites.size(), 2u);
  const wire::Welcome w = intake->AttachCapture(node.server_end, 43, "laptop", two);
  EXPECT_EQ(out_.ends.size(), 2u);
  EXPECT_EQ(Held(w), 0u);  // a new run numbers afresh
}

TEST_F(CaptureIntakeTest, ASilentNodeIsAlertedOnceAndItsReturnToo) {
  options_.offline_alert_seconds = 0.05;
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  SendAndAwaitAck(*intake, node, Chest(1, 10));
  io_.run_for(std::chrono::milliseconds(100));
  intake->Tick();
  intake->Tick();
  EXPECT_EQ(out_.Alerted("capture_offline"), 1);
  intake->HeardFromCapture(node.server_end.get());
  intake->Tick();
  EXPECT_EQ(out_.Alerted("capture_online"), 1);
  // Paused on purpose (the pipeline is behind) is not silence; the node gets heartbeats.
  intake->PauseReading();
  io_.run_for(std::chrono::milliseconds(100));
  intake->Tick();
  EXPECT_EQ(out_.Alerted("capture_offline"), 1);
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return node.got.back().has_heartbeat(); }));
  EXPECT_TRUE(intake->DetachCapture(node.server_end.get()));
  EXPECT_FALSE(intake->DetachCapture(node.server_end.get()));
}

TEST_F(CaptureIntakeTest, TheSameDeviceReconnectingReplacesItsOpenLink) {
  auto intake = MakeIntake();
  // The server detaches a link when it closes, as ReconstructionServer does.
  const auto detach = [&](FramedSocket* s) { intake->DetachCapture(s); };
  testing::LoopbackLink first(io_, 64, detach);
  intake->AttachCapture(first.server_end, 42, "laptop", kChestOnly);
  SendAndAwaitAck(*intake, first, Chest(1, 20));
  // The old link (a blackholed one, say) is still open when the node is back.
  testing::LoopbackLink second(io_, 64, detach);
  const wire::Welcome w = intake->AttachCapture(second.server_end, 42, "laptop", kChestOnly);
  EXPECT_EQ(Held(w), 20u);
  EXPECT_FALSE(first.server_end->open());
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return first.peer_closed; }));
  // The new link is the capture link: the old one's close did not detach it.
  EXPECT_TRUE(intake->CaptureBusy("spare laptop"));
  SendAndAwaitAck(*intake, second, Chest(21, 20));
  SessionCounters c;
  intake->AddCounters(&c);
  EXPECT_EQ(c.samples, 40u);
}

TEST_F(CaptureIntakeTest, AnotherDeviceIsRefusedWhileTheLinkIsOpen) {
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  EXPECT_FALSE(intake->CaptureBusy("spare laptop"));
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  EXPECT_TRUE(intake->CaptureBusy("spare laptop"));
  EXPECT_FALSE(intake->CaptureBusy("laptop"));
  intake->DetachCapture(node.server_end.get());
  EXPECT_FALSE(intake->CaptureBusy("spare laptop"));
}

TEST_F(CaptureIntakeTest, GivenUpTheLinkIsRefusedBusyTheTakeEndsAndTheRunIsResumedAfresh) {
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  SendAndAwaitAck(*intake, node, Chest(1, 20));
  intake->GiveUp("another server owns session ward-3 now");
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return node.peer_closed; }));
  EXPECT_EQ(node.got.back().error().code(), wire::ERROR_BUSY);
  ASSERT_EQ(out_.ends.size(), 1u);
  EXPECT_FALSE(intake->in_take());
  out_.ends[0].second();
  // The node comes back: what the logs hold is what is held.
  testing::LoopbackLink again(io_);
  EXPECT_EQ(Held(intake->AttachCapture(again.server_end, 42, "laptop", kChestOnly)), 20u);
  SendAndAwaitAck(*intake, again, Chest(21, 20));
}

TEST_F(CaptureIntakeTest, ANodeAtAnotherServerEndsTheTakeLeftHereAndAnswersItsOfflineAlert) {
  options_.offline_alert_seconds = 0.3;
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  SendAndAwaitAck(*intake, node, Chest(1, 10));
  intake->MovedTo("server-b");
  EXPECT_TRUE(intake->in_take()) << "the node is still here";
  intake->HeardFromCapture(node.server_end.get());  // its last message
  EXPECT_TRUE(intake->DetachCapture(node.server_end.get()));
  // Just gone: a status of B's held back by NATS, not a move.
  intake->MovedTo("server-b");
  EXPECT_TRUE(intake->in_take()) << "a link that just dropped was taken for a move";
  io_.run_for(std::chrono::milliseconds(400));
  intake->Tick();
  ASSERT_EQ(out_.Alerted("capture_offline"), 1);
  intake->MovedTo("server-b");
  EXPECT_FALSE(intake->in_take());
  ASSERT_EQ(out_.ends.size(), 1u);
  EXPECT_EQ(out_.Alerted("capture_online"), 1);
  // Said once, and the silence is no news while the take is being written, nor after.
  intake->MovedTo("server-b");
  io_.run_for(std::chrono::milliseconds(400));
  intake->Tick();
  out_.ends[0].second();
  intake->Tick();
  EXPECT_EQ(out_.Alerted("capture_online"), 1);
  EXPECT_EQ(out_.Alerted("capture_offline"), 1);
}

TEST_F(CaptureIntakeTest, WithAReplicaSamplesAreAcknowledgedOnceItHoldsThemToo) {
  FakeReplicas replicas;
  options_.replicas = &replicas;
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  intake->OnSamples(node.server_end.get(), Chest(1, 20));
  intake->OnSamples(node.server_end.get(), Chest(21, 20));
  ASSERT_EQ(replicas.state->published.size(), 2u);
  EXPECT_EQ(replicas.state->published[1].samples(0).sequence(), 21u);
  // Synced on disk, but the replica holds nothing yet.
  io_.run_for(std::chrono::milliseconds(200));
  EXPECT_TRUE(LastAck(node) == nullptr || Held(*LastAck(node)) == 0);
  replicas.Hold(1);
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return LastAck(node) && Held(*LastAck(node)) == 20; }));
  replicas.Hold(2);
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return Held(*LastAck(node)) == 40; }));
}

TEST_F(CaptureIntakeTest, AFailedReplicaRefusesTheNodeAndWhatItResendsIsReplicated) {
  FakeReplicas replicas;
  options_.replicas = &replicas;
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  intake->OnSamples(node.server_end.get(), Chest(1, 20));
  replicas.Hold(1);
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return LastAck(node) && Held(*LastAck(node)) == 20; }));
  intake->OnSamples(node.server_end.get(), Chest(21, 20));
  replicas.state->failed = Error{"the stream is gone"};
  replicas.state->changed();
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return node.peer_closed; }));
  ASSERT_TRUE(node.got.back().has_error());
  EXPECT_EQ(node.got.back().error().code(), wire::ERROR_STORAGE);
  EXPECT_EQ(out_.Alerted("recording_failed"), 1);
  EXPECT_EQ(Held(*LastAck(node)), 20u);
  // The node comes back and sends again what was not acknowledged: it is
  // new to the intake (not a duplicate), so it goes to the replica again.
  testing::LoopbackLink again(io_);
  EXPECT_EQ(Held(intake->AttachCapture(again.server_end, 42, "laptop", kChestOnly)), 20u);
  intake->OnSamples(again.server_end.get(), Chest(21, 20));
  ASSERT_EQ(replicas.state->published.size(), 3u);
  EXPECT_EQ(replicas.state->published[2].samples(0).sequence(), 21u);
  replicas.Hold(3);
  ASSERT_TRUE(
      testing::RunUntil(io_, [&] { return LastAck(again) && Held(*LastAck(again)) == 40; }));
  EXPECT_EQ(out_.Alerted("recording_resumed"), 1);
}

TEST_F(CaptureIntakeTest, TheEndOfATakeWaitsForTheReplica) {
  FakeReplicas replicas;
  options_.replicas = &replicas;
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  wire::SampleBatch last = Chest(1, 30);
  last.set_end_of_take(true);
  // Synced, but not replicated: the take is not ended, nothing acknowledged.
  intake->OnSamples(node.server_end.get(), last);
  io_.run_for(std::chrono::milliseconds(150));
  EXPECT_TRUE(out_.ends.empty());
  EXPECT_TRUE(LastAck(node) == nullptr || !LastAck(node)->end_of_take());
  // Replicated: the take is written, then its end acknowledged.
  replicas.Hold(1);
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return !out_.ends.empty(); }));
  out_.ends[0].second();
  ASSERT_TRUE(
      testing::RunUntil(io_, [&] { return LastAck(node) && LastAck(node)->end_of_take(); }));
  EXPECT_EQ(Held(*LastAck(node)), 30u);
}

TEST_F(CaptureIntakeTest, AReplicaThatCannotBeReadRefusesTheNodeUntilItCan) {
  FakeReplicas replicas;
  replicas.state->unreadable = true;
  options_.replicas = &replicas;
  auto intake = MakeIntake();
  testing::LoopbackLink node(io_);
  // It may hold what another server told the node is safe: nothing is assumed.
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return node.peer_closed; }));
  EXPECT_EQ(node.got.back().error().code(), wire::ERROR_STORAGE);
  EXPECT_TRUE(out_.starts.empty());
  replicas.state->unreadable = false;
  testing::LoopbackLink again(io_);
  intake->AttachCapture(again.server_end, 42, "laptop", kChestOnly);
  intake->OnSamples(again.server_end.get(), Chest(1, 20));
  replicas.Hold(1);
  ASSERT_TRUE(
      testing::RunUntil(io_, [&] { return LastAck(again) && Held(*LastAck(again)) == 20; }));
}

// Reading back an hour of one patient takes seconds, which every session
// of the server would wait on its io thread: it is read on a thread of its
// own, and the node is welcomed once it is.
TEST_F(CaptureIntakeTest, ARunIsReadBackOffTheIoThreadAndItsNodeWelcomedOnceItIs) {
  LeaveUnfinishedTake(300);  // by a server without a replica
  FakeReplicas replicas;
  std::promise<void> stream_read;
  replicas.state->gate = stream_read.get_future().share();
  options_.replicas = &replicas;
  options_.read_back_wait_seconds = 0.02;
  RecordedIntake restarted;
  auto intake = MakeIntake(restarted);
  EXPECT_FALSE(intake->ReadBack(42)) << "the stream's copy is still being read";
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return replicas.state->runs == 1; }));
  EXPECT_FALSE(intake->ReadBack(42));
  EXPECT_EQ(replicas.state->runs, 1) << "asked again, read again";
  stream_read.set_value();
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return intake->ReadBack(42); }));
  testing::LoopbackLink node(io_);
  // What only the log holds is given to the stream again, and acknowledged
  // once the stream holds it: not waited for on the io thread.
  EXPECT_EQ(Held(intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly)), 0u);
  EXPECT_EQ(replicas.state->published.size(), 3u);
  replicas.Hold(replicas.state->published.size());
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return LastAck(node) && Held(*LastAck(node)) == 300; }));
  EXPECT_EQ(replicas.state->runs, 1) << "the welcome read the run again";
  EXPECT_TRUE(intake->ReadBack(42)) << "the run attached is read back again";
  // Carried on: the take's frames are rebuilt and the node's next samples follow them.
  intake->OnSamples(node.server_end.get(), Chest(301, 20));
  replicas.Hold(replicas.state->published.size());
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return LastAck(node) && Held(*LastAck(node)) == 320; }));
  ASSERT_EQ(restarted.starts.size(), 1u);
  ASSERT_EQ(restarted.frames.size(), 320u);
  EXPECT_FALSE(restarted.frames[299].second);
  EXPECT_TRUE(restarted.frames[300].second);
}

// A run only the stream holds (its server died with its disk) is written
// here while it is read back: a take of this server's, known to the
// history, which the node's samples then carry on.
TEST_F(CaptureIntakeTest, ARunOnlyTheStreamHoldsIsTakenOverAsItIsReadBack) {
  Result<std::unique_ptr<HistoryStore>> history = HistoryStore::Open(scratch_.path());
  ASSERT_TRUE(history) << history.error().message;
  options_.history = history->get();
  FakeReplicas replicas;
  replicas.state->runs_held[42] = {Chest(1, 100), Chest(101, 100)};
  options_.replicas = &replicas;
  RecordedIntake out;
  auto intake = MakeIntake(out);
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return intake->ReadBack(42); }));
  testing::LoopbackLink node(io_);
  EXPECT_EQ(Held(intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly)), 200u);
  ASSERT_EQ(out.starts.size(), 1u);
  const std::filesystem::path take = out.starts[0].bvh_path.parent_path();
  EXPECT_EQ(*ReadFile(take / "run"), "42");
  Result<std::optional<RecordingRow>> row = (*history)->FindRecording(take);
  ASSERT_TRUE(row && *row);
  EXPECT_EQ(intake->recording_id(), (*row)->id);
  EXPECT_EQ(out.starts[0].recording_id, (*row)->id);
  intake->OnSamples(node.server_end.get(), Chest(201, 20));
  replicas.Hold(replicas.state->published.size());
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return LastAck(node) && Held(*LastAck(node)) == 220; }));
  Result<SampleLog> log = ReadSampleLog(take / "capture.pwlog");
  ASSERT_TRUE(log) << log.error().message;
  EXPECT_FALSE(log->torn_tail);
  ASSERT_EQ(log->batches.size(), 3u);
  EXPECT_EQ(log->batches[2].samples(0).sequence(), 201u);
  EXPECT_EQ(out.Alerted("recording_damaged"), 0);
  EXPECT_EQ(replicas.state->published.size(), 1u)
      << "the stream's own batches were sent back to it";
  for (const std::string& line : log_)
    EXPECT_EQ(line.find("not the log that was read"), std::string::npos) << line;
}

// A takeover is written as the stream is read, and is no take of the run
// until its log is whole: one cut short is done again, not carried on.
TEST_F(CaptureIntakeTest, ATakeoverCutShortIsNoTakeOfTheRunAndIsDoneAgain) {
  FakeReplicas replicas;
  replicas.state->runs_held[42] = {Chest(1, 100), Chest(101, 100)};
  replicas.state->fail_after = 1;
  options_.replicas = &replicas;
  RecordedIntake out;
  auto intake = MakeIntake(out);
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return intake->ReadBack(42); }));
  testing::LoopbackLink node(io_);
  intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly);
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return node.peer_closed; }));
  EXPECT_EQ(node.got.back().error().code(), wire::ERROR_STORAGE);
  EXPECT_TRUE(out.starts.empty());
  ExpectNoTake();
  replicas.state->fail_after = -1;
  testing::LoopbackLink again(io_);
  ExpectTakenOver(*intake, out, again);
  ASSERT_FALSE(HasFatalFailure());
}

// A takeover this server cannot write (its disk) is no take that goes on
// without what the stream held: the node is refused until it can be written.
TEST_F(CaptureIntakeTest, ATakeoverThatCannotBeWrittenRefusesTheNodeUntilItCan) {
  FakeReplicas replicas;
  replicas.state->runs_held[42] = {Chest(1, 100), Chest(101, 100)};
  options_.replicas = &replicas;
  options_.takeover_retry_seconds = 2;
  RecordedIntake out;
  auto intake = MakeIntake(out);
  // No folder can be made for the session.
  ASSERT_TRUE(WriteFileAtomically(scratch_.path() / "ward-3", "in the way"));
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return intake->ReadBack(42); }));
  testing::LoopbackLink node(io_);
  EXPECT_EQ(Held(intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly)), 0u)
      << "what the stream holds was said to be held here";
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return node.peer_closed; }));
  EXPECT_EQ(node.got.back().error().code(), wire::ERROR_STORAGE);
  EXPECT_EQ(out.Alerted("recording_failed"), 1);
  EXPECT_TRUE(out.starts.empty());
  // Not read and written again at once (each try reads the whole run).
  std::string why;
  EXPECT_FALSE(intake->ReadBack(42, kChestOnly, &why));
  EXPECT_NE(why.find("could not be written here from the cluster's stream"), std::string::npos)
      << why;
  EXPECT_EQ(replicas.state->runs, 1);
  std::filesystem::remove(scratch_.path() / "ward-3");
  testing::LoopbackLink again(io_);
  ExpectTakenOver(*intake, out, again);
  ASSERT_FALSE(HasFatalFailure());
  intake->OnSamples(again.server_end.get(), Chest(201, 20));
  replicas.Hold(replicas.state->published.size());
  ASSERT_TRUE(
      testing::RunUntil(io_, [&] { return LastAck(again) && Held(*LastAck(again)) == 220; }));
  EXPECT_EQ(out.Alerted("recording_resumed"), 1);
}

// Given up while another server's take was being written from the stream:
// that server may store more of the run meanwhile, so what was written is
// no take, and the run is taken over afresh when the node comes back.
TEST_F(CaptureIntakeTest, ATakeoverGivenUpMidReadLeavesNoTake) {
  FakeReplicas replicas;
  replicas.state->runs_held[42] = {Chest(1, 100), Chest(101, 100), Chest(201, 100)};
  std::promise<void> second_batch;
  replicas.state->between = second_batch.get_future().share();
  options_.replicas = &replicas;
  options_.read_back_wait_seconds = 0.02;
  RecordedIntake out;
  auto intake = MakeIntake(out);
  EXPECT_FALSE(intake->ReadBack(42));
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return replicas.state->runs == 1; }));
  intake->GiveUp("another server owns session ward-3 now");
  // The next read is held up before it reads anything: what is on disk
  // then is what the read given up left.
  std::promise<void> next_read;
  replicas.state->gate = next_read.get_future().share();  // the first read is past it
  second_batch.set_value();
  ASSERT_TRUE(testing::RunUntil(io_, [&] {
    intake->ReadBack(42);
    return replicas.state->runs == 2;
  }));
  ExpectNoTake();
  EXPECT_EQ(replicas.state->handed_before_stop, 2) << "the read given up went on to the end";
  next_read.set_value();
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return intake->ReadBack(42); }));
  testing::LoopbackLink node(io_);
  EXPECT_EQ(Held(intake->AttachCapture(node.server_end, 42, "laptop", kChestOnly)), 300u);
  ASSERT_EQ(out.starts.size(), 1u);
  int takes = 0;
  for (const auto& e : std::filesystem::directory_iterator(scratch_.path() / "ward-3"))
    takes += std::filesystem::exists(e.path() / "run");
  EXPECT_EQ(takes, 1) << "the takeover given up was kept as a take too";
}

TEST_F(CaptureIntakeTest, ARunReadBackBeforeTheSessionWasGivenUpIsReadAgain) {
  FakeReplicas replicas;
  std::promise<void> stream_read;
  replicas.state->gate = stream_read.get_future().share();
  options_.replicas = &replicas;
  options_.read_back_wait_seconds = 0.02;
  auto intake = MakeIntake();
  EXPECT_FALSE(intake->ReadBack(42));
  // Another server owned the session meanwhile, and may have stored more of the run.
  intake->GiveUp("another server owns session ward-3 now");
  stream_read.set_value();
  ASSERT_TRUE(testing::RunUntil(io_, [&] { return intake->ReadBack(42); }));
  EXPECT_EQ(replicas.state->runs, 2) << "what was read before the session was given up is used";
}

}  // namespace
}  // namespace posewatch
