// Patients wear what they wear: a capture node says which remotes it has,
// and the session reconstructs from exactly those (a database of that set,
// made on first use), or shows the trunk's posture alone; it never fails.

#include <thread>

#include "tests/server/server_fixture.h"

namespace posewatch {
namespace {

constexpr SensorSite kWaist = SensorSite::kWaist;

class WornRemotes : public testing::ServerTest {
 protected:
  // Sends SITES a second at a time (for up to SECONDS) until a pose passes PRED.
  bool StreamUntilPose(asio::ip::tcp::socket& node, asio::ip::tcp::socket& viewer, FrameDecoder* d,
                       const std::vector<SensorSite>& sites, int seconds,
                       const std::function<bool(const wire::PoseFrame&)>& pred) {
    for (int s = 0; s < seconds; ++s) {
      Send(node, Batch(1 + 100 * s, 100, 1'000'000, sites));
      // Until such a pose, or the next status (a second later, at most).
      std::optional<wire::Envelope> e = ReadUntil(viewer, d, [&](const wire::Envelope& m) {
        return (m.has_pose() && pred(m.pose())) || m.has_status();
      });
      if (!e) return false;
      if (e->has_pose()) return true;
    }
    return false;
  }
};

TEST_F(WornRemotes, TheStatusGivesTodaysTimeInEachPostureAndActivity) {
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  FrameDecoder vd;
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello(7, {kWaist}));
  // Stamped now: the day of a segment is its start's on the node's clock.
  const int64_t t0 = WallClockMicros() - 5'000'000;
  constexpr int64_t kDayUs = int64_t{86400} * 1'000'000;
  if (t0 / kDayUs != (t0 + 20'000'000) / kDayUs) GTEST_SKIP() << "too close to midnight (UTC)";
  for (int s = 0; s < 4; ++s) Send(node, Batch(1 + 100 * s, 100, t0, {kWaist}));
  // The posture in progress counts.
  std::optional<wire::Envelope> st = ReadUntil(viewer, &vd, [](const wire::Envelope& e) {
    return e.has_status() && e.status().today_posture_seconds().contains("upright");
  });
  ASSERT_TRUE(st) << "no day totals in the status";
  EXPECT_GT(st->status().today_posture_seconds().at("upright"), 0.5);
  // Once the take has ended its closed segments are what counts.
  wire::Envelope last = Batch(401, 100, t0, {kWaist});
  last.mutable_samples()->set_end_of_take(true);
  Send(node, last);
  st = ReadUntil(viewer, &vd,
                 [](const wire::Envelope& e) { return e.has_status() && e.status().take_ended(); });
  ASSERT_TRUE(st) << "the take did not end";
  EXPECT_GT(st->status().today_posture_seconds().at("upright"), 3);
  double activities = 0;
  for (const auto& [label, seconds] : st->status().today_activity_seconds()) activities += seconds;
  EXPECT_GT(activities, 3);
  EXPECT_LE(activities, 5);  // the take's 5 s, once
}

TEST_F(WornRemotes, ABeltRemoteAloneGetsItsPostureNeverAFailure) {
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  FrameDecoder vd;
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello(7, {kWaist}));
  ASSERT_TRUE(StreamUntilPose(node, viewer, &vd, {kWaist}, 5, [](const wire::PoseFrame& p) {
    return p.trunk_only();
  })) << "no trunk-only pose";
  // The status says the posture (the belt remote stands upright: accel +y).
  std::optional<wire::Envelope> st = ReadUntil(viewer, &vd, [](const wire::Envelope& e) {
    return e.has_status() && e.status().posture() == "upright";
  });
  ASSERT_TRUE(st) << "no posture in the status";
  EXPECT_GT(st->status().posture_seconds().at("upright"), 0.5);
  EXPECT_EQ(st->status().present_sites(), 1u << static_cast<int>(kWaist));
  EXPECT_EQ(Counters().refused, 0u);
  // Where the time went, and how long poses took, is in the status too.
  const auto& stages = st->status().stage_seconds();
  for (const char* stage :
       {"decode", "intake", "store", "merge", "reconstruction", "surveillance"}) {
    ASSERT_TRUE(stages.contains(stage)) << stage;
    EXPECT_GT(stages.at(stage), 0) << stage;
  }
  EXPECT_GT(st->status().pose_latency_p99_ms(), 0);
  EXPECT_GE(st->status().pose_latency_p99_ms(), st->status().pose_latency_p50_ms());
  const SessionCounters c = Counters();
  EXPECT_GT(c.batches, 0u);
  EXPECT_GT(c.pose_latency.count(), 0u);
}

TEST_F(WornRemotes, FourOfFiveAreReconstructedFromThoseFour) {
  asio::ip::tcp::socket viewer = Connect();
  Write(viewer, ViewerHello());
  FrameDecoder vd;
  asio::ip::tcp::socket node = Connect();
  const std::vector<SensorSite> four = {SensorSite::kRightWrist, SensorSite::kLeftAnkle,
                                        SensorSite::kRightAnkle, SensorSite::kChest};
  Write(node, CaptureHello(7, four));
  // Trunk-only poses while the set's database is built, then reconstructed ones.
  const bool reconstructed = StreamUntilPose(
      node, viewer, &vd, four, 60, [](const wire::PoseFrame& p) { return !p.trunk_only(); });
  ASSERT_TRUE(reconstructed) << "never reconstructed";
  bool said = false;
  for (const std::string& line : LogLines()) {
    said |= line.find("reconstructing from right_wrist+left_ankle+right_ankle+chest") !=
            std::string::npos;
  }
  EXPECT_TRUE(said);
}

TEST_F(WornRemotes, AHelloWithBadSitesOrASampleFromAnUndeclaredSiteIsRefused) {
  EXPECT_NE(ExpectRefused(Hello(kProtocolVersion, wire::ROLE_CAPTURE, "ward-3", capture_token_, 7,
                                "test", {static_cast<uint32_t>(kSensorSiteCount)}),
                          wire::ERROR_MALFORMED)
                .find("out of range"),
            std::string::npos);
  EXPECT_NE(ExpectRefused(Hello(kProtocolVersion, wire::ROLE_CAPTURE, "ward-3", capture_token_, 7,
                                "test", {4, 4}),
                          wire::ERROR_MALFORMED)
                .find("chest listed twice"),
            std::string::npos);
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello(7, {kWaist}));
  Send(node, Batch(1, 3, 1'000'000, {SensorSite::kLeftWrist}));
  EXPECT_NE(ExpectRefusedOn(node, wire::ERROR_MALFORMED).find("no remote at that site"),
            std::string::npos);
}

TEST_F(WornRemotes, TheSameRunWithOtherRemotesStartsANewTake) {
  {
    asio::ip::tcp::socket node = Connect();
    Write(node, CaptureHello(7, {kWaist}));
    FrameDecoder d;
    Send(node, Batch(1, 50, 1'000'000, {kWaist}));
    ASSERT_TRUE(ReadUntil(node, &d, [](const wire::Envelope& e) {
      return e.has_ack() && Positions(e.ack().received())[static_cast<uint32_t>(kWaist)] == 50;
    }));
  }
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello(7, {kWaist, SensorSite::kChest}));
  FrameDecoder d;
  std::optional<wire::Envelope> w =
      ReadUntil(node, &d, [](const wire::Envelope& e) { return e.has_welcome(); });
  ASSERT_TRUE(w);
  // The waist's position carries on; the chest starts.
  EXPECT_EQ(Positions(w->welcome().received())[static_cast<uint32_t>(kWaist)], 50u);
  Send(node, Batch(51, 20, 1'500'000, {kWaist}));
  Send(node, Batch(1, 20, 1'500'000, {SensorSite::kChest}));
  ASSERT_TRUE(AwaitAck(node, &d, 20));
  int takes = 0;
  for (const std::string& line : LogLines())
    takes += line.find("take started") != std::string::npos;
  EXPECT_EQ(takes, 2);
}

TEST_F(WornRemotes, AResendFromARemoteNoLongerWornIsADuplicateNotARefusal) {
  const std::vector<SensorSite> two = {kWaist, SensorSite::kChest};
  {
    asio::ip::tcp::socket node = Connect();
    Write(node, CaptureHello(7, two));
    FrameDecoder d;
    Send(node, Batch(1, 30, 1'000'000, two));
    ASSERT_TRUE(AwaitAck(node, &d, 30));
  }
  // Restarted with the chest remote gone: the spool resends what it held.
  asio::ip::tcp::socket node = Connect();
  Write(node, CaptureHello(7, {kWaist}));
  FrameDecoder d;
  Send(node, Batch(1, 30, 1'000'000, two));
  Send(node, Batch(31, 10, 1'000'000, {kWaist}));
  ASSERT_TRUE(ReadUntil(node, &d, [](const wire::Envelope& e) {
    return e.has_ack() && Positions(e.ack().received())[static_cast<uint32_t>(kWaist)] == 40;
  })) << "refused";
  EXPECT_EQ(Counters().duplicates, 60u);
  EXPECT_EQ(Counters().refused, 0u);
}

}  // namespace
}  // namespace posewatch
