#include "server/session/viewer_room.h"

#include <gtest/gtest.h>

#include "tests/support/loopback_link.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

using Viewer = testing::LoopbackLink;

class ViewerRoomTest : public ::testing::Test {
 protected:
  // QUEUE: how many messages the room's end holds for a viewer that is not reading.
  Viewer& Join(ViewerRoom& room, bool may_acknowledge, size_t queue = 64) {
    Viewer& v = *viewers_.emplace_back(std::make_unique<Viewer>(io_, queue));
    wire::Envelope status;
    status.mutable_status()->set_capture_connected(true);
    room.Add(v.server_end, may_acknowledge, &status);
    return v;
  }
  // Runs the io until V has been sent COUNT messages in all (or 5 s).
  void Await(const Viewer& v, size_t count) {
    ASSERT_TRUE(testing::RunUntil(io_, [&] { return v.got.size() >= count; }));
  }
  std::unique_ptr<HistoryStore> History(
      HistoryStore::Access access = HistoryStore::Access::kWrite) {
    Result<std::unique_ptr<HistoryStore>> h = HistoryStore::Open(scratch_.path(), access);
    EXPECT_TRUE(h) << h.error().message;
    return h ? std::move(*h) : nullptr;
  }
  ViewerRoom Room(HistoryStore* history) {
    wire::Envelope skeleton;
    skeleton.mutable_skeleton()->set_name("test rig");
    return ViewerRoom("ward-3", skeleton, history,
                      [this](const std::string& line) { log_.push_back(line); });
  }
  // A fall raised in ROOM and acknowledged by Nurse Jo, as V (joined, with
  // nothing else sent to it) sees it; returns the acknowledgement.
  wire::AlertAck RaiseAndAcknowledge(ViewerRoom& room, Viewer& v) {
    wire::AlertAck ack;
    room.Raise(Event("fall", AlertSeverity::kCritical), 0);
    Await(v, 4);
    if (HasFatalFailure()) return ack;
    ack.set_id(v.got.back().alert().id());
    EXPECT_TRUE(room.Acknowledge(ack, "Nurse Jo"));
    Await(v, 5);
    if (HasFatalFailure()) return ack;
    EXPECT_EQ(v.got.back().alert().state(), wire::ALERT_ACKNOWLEDGED);
    return ack;
  }
  static AlertEvent Event(const std::string& kind, AlertSeverity severity) {
    return {kind, severity, 12.5, kind + " happened", {{"tilt_deg", 80}}};
  }

  asio::io_context io_;
  testing::ScratchDir scratch_;
  std::vector<std::unique_ptr<Viewer>> viewers_;
  std::vector<std::string> log_;
};

TEST_F(ViewerRoomTest, AJoiningViewerGetsWelcomeSkeletonOpenAlertsThenStatus) {
  std::unique_ptr<HistoryStore> history = History();
  {
    // Raised before a restart: one still open, one closed.
    ViewerRoom before = Room(history.get());
    before.Raise(Event("fall", AlertSeverity::kCritical), 0);
    before.Raise(Event("remote_lost", AlertSeverity::kWarning), 0);
  }
  Result<std::vector<AlertRow>> rows = history->Alerts("ward-3", true);
  ASSERT_TRUE(rows && rows->size() == 2);
  ASSERT_TRUE(*history->SetAlertState((*rows)[1].id, "closed", "Nurse Jo", 1));

  ViewerRoom room = Room(history.get());
  Viewer& v = Join(room, true);
  Await(v, 4);
  ASSERT_EQ(v.got.size(), 4u);
  ASSERT_TRUE(v.got[0].has_welcome());
  EXPECT_TRUE(v.got[0].welcome().may_acknowledge());
  EXPECT_EQ(v.got[0].welcome().session_id(), "ward-3");
  EXPECT_EQ(v.got[1].skeleton().name(), "test rig");
  ASSERT_TRUE(v.got[2].has_alert());
  EXPECT_EQ(v.got[2].alert().kind(), "fall");
  EXPECT_EQ(v.got[2].alert().id(), static_cast<uint64_t>((*rows)[0].id));
  ASSERT_TRUE(v.got[3].has_status());
  EXPECT_TRUE(v.got[3].status().capture_connected());
  EXPECT_EQ(v.got[3].status().viewers(), 1);
  EXPECT_EQ(room.size(), 1u);
}

TEST_F(ViewerRoomTest, AnAlertIsStoredThenShownToEveryViewer) {
  std::unique_ptr<HistoryStore> history = History();
  ViewerRoom room = Room(history.get());
  Viewer& a = Join(room, true);
  Viewer& b = Join(room, false);
  room.Raise(Event("fall", AlertSeverity::kCritical), 0);
  room.Raise(Event("remote_back", AlertSeverity::kInfo), 0);
  Await(a, 5);
  Await(b, 5);
  Result<std::vector<AlertRow>> rows = history->Alerts("ward-3", false);
  ASSERT_TRUE(rows && rows->size() == 2);
  for (Viewer* v : {&a, &b}) {
    const wire::Alert& fall = v->got[v->got.size() - 2].alert();
    EXPECT_EQ(fall.kind(), "fall");
    EXPECT_EQ(fall.id(), static_cast<uint64_t>((*rows)[0].id));
    EXPECT_EQ(fall.state(), wire::ALERT_OPEN);
    EXPECT_EQ(fall.evidence().at("tilt_deg"), 80);
    EXPECT_EQ(v->got.back().alert().kind(), "remote_back");
  }
  // A viewer joining later is shown the fall, not the informational one.
  Viewer& late = Join(room, false);
  Await(late, 4);
  EXPECT_EQ(late.got[2].alert().kind(), "fall");
  EXPECT_TRUE(late.got[3].has_status());
  EXPECT_EQ(late.got[3].status().viewers(), 3);
}

TEST_F(ViewerRoomTest, AnAcknowledgementIsStoredThenShownAndAClosedAlertIsNotShownAgain) {
  std::unique_ptr<HistoryStore> history = History();
  ViewerRoom room = Room(history.get());
  Viewer& v = Join(room, true);
  const wire::AlertAck ack = RaiseAndAcknowledge(room, v);
  if (HasFatalFailure()) return;
  EXPECT_EQ(v.got.back().alert().acknowledged_by(), "Nurse Jo");
  Result<std::vector<AlertRow>> stored = history->Alerts("ward-3", true);
  ASSERT_TRUE(stored && stored->size() == 1u);
  EXPECT_EQ((*stored)[0].state, "acknowledged");
  wire::AlertAck close = ack;
  close.set_close(true);
  ASSERT_TRUE(room.Acknowledge(close, "Nurse Jo"));
  Await(v, 6);
  EXPECT_EQ(v.got.back().alert().state(), wire::ALERT_CLOSED);
  EXPECT_TRUE(history->Alerts("ward-3", true)->empty());
  // Closed: nothing to do, nothing sent.
  ASSERT_TRUE(room.Acknowledge(close, "Nurse Jo"));
  Viewer& late = Join(room, false);
  Await(late, 3);
  EXPECT_TRUE(late.got[2].has_status());
  io_.run_for(std::chrono::milliseconds(50));
  EXPECT_EQ(v.got.size(), 6u);
}

TEST_F(ViewerRoomTest, AnAcknowledgementTheHistoryCannotStoreChangesNothing) {
  {
    std::unique_ptr<HistoryStore> writer = History();
    Room(writer.get()).Raise(Event("fall", AlertSeverity::kCritical), 0);
  }
  // A history that cannot be written: the open alert is there, its acknowledgement cannot be.
  std::unique_ptr<HistoryStore> read_only = History(HistoryStore::Access::kRead);
  ViewerRoom room = Room(read_only.get());
  Viewer& v = Join(room, true);
  Await(v, 4);
  ASSERT_TRUE(v.got[2].has_alert());
  wire::AlertAck ack;
  ack.set_id(v.got[2].alert().id());
  Status s = room.Acknowledge(ack, "Nurse Jo");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("could not be stored"), std::string::npos);
  io_.run_for(std::chrono::milliseconds(100));
  EXPECT_EQ(v.got.size(), 4u);  // nobody was shown it
  std::unique_ptr<HistoryStore> writer = History();
  ASSERT_TRUE(writer);
  Result<std::vector<AlertRow>> stored = writer->Alerts("ward-3", true);
  ASSERT_TRUE(stored && stored->size() == 1u);
  EXPECT_EQ((*stored)[0].state, "open");
}

TEST_F(ViewerRoomTest, WithoutAHistoryAlertsStillReachViewersAndCanBeAcknowledged) {
  ViewerRoom room = Room(nullptr);
  Viewer& v = Join(room, true);
  RaiseAndAcknowledge(room, v);
}

TEST_F(ViewerRoomTest, AViewerThatDoesNotReadLosesOldPosesAndKeepsItsPlace) {
  ViewerRoom room = Room(nullptr);
  Viewer& slow = Join(room, false, /*queue=*/8);
  wire::Envelope pose;
  // Nothing runs the io meanwhile: the queue only fills.
  for (int i = 0; i < 20; ++i) {
    pose.mutable_pose()->set_sequence(i + 1);
    room.Broadcast(pose, true);
  }
  EXPECT_GT(room.dropped(), 0u);
  EXPECT_TRUE(slow.server_end->open());
  EXPECT_EQ(room.size(), 1u);
  ASSERT_TRUE(testing::RunUntil(io_, [&] {
    return !slow.got.empty() && slow.got.back().has_pose() && slow.server_end->queued() == 0;
  }));
  EXPECT_EQ(slow.got.back().pose().sequence(), 20u);  // the newest pose is never the one dropped
}

TEST_F(ViewerRoomTest, TheStatusCarriesTheLastFiveActivities) {
  ViewerRoom room = Room(nullptr);
  Viewer& v = Join(room, false);
  for (int i = 0; i < 7; ++i) {
    room.RememberSegment({i % 2 ? "walk" : "sit", i * 10.0, i * 10.0 + 9, 0.8, 3});
  }
  wire::Envelope status;
  room.SendStatus(&status, nullptr);
  Await(v, 4);
  const wire::SessionStatus& s = v.got.back().status();
  ASSERT_EQ(s.recent_activities_size(), 5);
  EXPECT_EQ(s.recent_activities(0).start(), 20);
  EXPECT_EQ(s.recent_activities(4).label(), "sit");
  room.Remove(v.server_end.get());
  EXPECT_EQ(room.size(), 0u);
}

// Alerts relayed from other servers: each server's history numbers its own,
// so the room gives them ids of its own and keeps where they came from.
TEST_F(ViewerRoomTest, RelayedAlertsGetTheRoomsIdsAndKeepWhereTheyWereRaised) {
  ViewerRoom room = Room(nullptr);
  Viewer& v = Join(room, true);
  Await(v, 3);  // welcome, skeleton, status
  const auto alert = [](uint64_t id, wire::AlertState state) {
    wire::Envelope e;
    e.mutable_alert()->set_id(id);
    e.mutable_alert()->set_kind("fall");
    e.mutable_alert()->set_severity(wire::SEVERITY_CRITICAL);
    e.mutable_alert()->set_state(state);
    return e;
  };
  room.ShowRelayed(alert(1, wire::ALERT_OPEN), "server-a");
  room.ShowRelayed(alert(1, wire::ALERT_OPEN), "server-c");    // another server's alert 1
  room.ShowRelayed(alert(9, wire::ALERT_CLOSED), "server-a");  // never shown: nothing
  Await(v, 5);
  io_.run_for(std::chrono::milliseconds(20));
  ASSERT_EQ(v.got.size(), 5u);
  const uint64_t a1 = v.got[3].alert().id(), c1 = v.got[4].alert().id();
  EXPECT_NE(a1, c1);
  EXPECT_GE(a1, uint64_t{1} << 63) << "never one of a history's ids";
  ASSERT_TRUE(room.RelayedAlert(a1));
  EXPECT_EQ(room.RelayedAlert(a1)->server, "server-a");
  EXPECT_EQ(room.RelayedAlert(a1)->id, 1u);
  EXPECT_EQ(room.RelayedAlert(c1)->server, "server-c");
  EXPECT_FALSE(room.RelayedAlert(1)) << "the room's own ids are not relayed ones";

  // A's change comes back under the room's id; closed, it is gone.
  room.ShowRelayed(alert(1, wire::ALERT_ACKNOWLEDGED), "server-a");
  room.ShowRelayed(alert(1, wire::ALERT_CLOSED), "server-c");
  Await(v, 7);
  EXPECT_EQ(v.got[5].alert().id(), a1);
  EXPECT_EQ(v.got[5].alert().state(), wire::ALERT_ACKNOWLEDGED);
  EXPECT_EQ(v.got[6].alert().id(), c1);
  EXPECT_FALSE(room.RelayedAlert(c1));

  // A viewer joining gets the one still open, under the same id.
  Viewer& later = Join(room, true);
  Await(later, 4);
  EXPECT_EQ(later.got[2].alert().id(), a1);

  // No longer followed: forgotten, and a viewer joining is not shown it.
  room.ForgetRelayed();
  EXPECT_FALSE(room.RelayedAlert(a1));
  Viewer& last = Join(room, true);
  Await(last, 3);
  io_.run_for(std::chrono::milliseconds(20));
  EXPECT_EQ(last.got.size(), 3u);
  EXPECT_TRUE(last.got[2].has_status());
}

// The capture server's status stands in for the room's own while it keeps coming.
TEST_F(ViewerRoomTest, ARelayedStatusStandsInForTheRoomsOwnWithItsViewerCount) {
  ViewerRoom room = Room(nullptr);
  Viewer& v = Join(room, true);
  Await(v, 3);
  wire::Envelope relayed;
  relayed.mutable_status()->set_capture_connected(true);
  relayed.mutable_status()->set_viewers(40);  // the other server's
  room.ShowRelayed(relayed, "server-a");
  Await(v, 4);
  EXPECT_TRUE(v.got[3].status().capture_connected());
  EXPECT_EQ(v.got[3].status().viewers(), 1);
  EXPECT_TRUE(room.relaying());
  wire::Envelope own;
  own.mutable_status()->set_capture_connected(false);
  room.SendStatus(&own, nullptr);  // not sent: the relayed one stands in
  Viewer& joined = Join(room, true);
  Await(joined, 3);
  EXPECT_TRUE(joined.got[2].status().capture_connected()) << "the relayed status, on joining";
  EXPECT_EQ(joined.got[2].status().viewers(), 2);
  io_.run_for(std::chrono::milliseconds(20));
  EXPECT_EQ(v.got.size(), 4u);
  room.StopRelaying();
  room.SendStatus(&own, nullptr);
  Await(v, 5);
  EXPECT_FALSE(v.got[4].status().capture_connected());
}

}  // namespace
}  // namespace posewatch
