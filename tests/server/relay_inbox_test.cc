#include "server/session/relay_inbox.h"

#include <gtest/gtest.h>

namespace posewatch {
namespace {

Relayed Pose(uint64_t sequence) {
  Relayed r;
  r.message.mutable_pose()->set_sequence(sequence);
  return r;
}

Relayed Status() {
  Relayed r;
  r.message.mutable_status()->set_capture_connected(true);
  return r;
}

Relayed Alert(uint64_t id) {
  Relayed r;
  r.message.mutable_alert()->set_id(id);
  return r;
}

TEST(RelayInbox, TheIoThreadIsToldOnceUntilItTakesWhatWaitsInOrder) {
  RelayInbox inbox(8);
  EXPECT_TRUE(inbox.Push(Pose(1)));
  EXPECT_FALSE(inbox.Push(Alert(7))) << "told already";
  std::deque<Relayed> taken = inbox.Take();
  ASSERT_EQ(taken.size(), 2u);
  EXPECT_EQ(taken[0].message.pose().sequence(), 1u);
  EXPECT_EQ(taken[1].message.alert().id(), 7u);
  EXPECT_TRUE(inbox.Push(Pose(2))) << "told again after a take";
  EXPECT_EQ(inbox.dropped_poses() + inbox.dropped_others(), 0u);
}

// The io thread behind: poses go first, then statuses, then the oldest.
TEST(RelayInbox, WhenFullPosesGoFirstThenStatusesThenTheOldest) {
  RelayInbox inbox(3);
  inbox.Push(Pose(1));
  inbox.Push(Status());
  inbox.Push(Pose(2));
  inbox.Push(Pose(3));    // full: this pose is dropped
  inbox.Push(Alert(7));   // full: the oldest pose makes room
  inbox.Push(Alert(8));   // and the next
  inbox.Push(Alert(9));   // no pose left: the status
  inbox.Push(Alert(10));  // nothing but alerts: the oldest of all
  EXPECT_EQ(inbox.dropped_poses(), 3u);
  EXPECT_EQ(inbox.dropped_others(), 2u);
  std::deque<Relayed> taken = inbox.Take();
  ASSERT_EQ(taken.size(), 3u);
  EXPECT_EQ(taken[0].message.alert().id(), 8u);
  EXPECT_EQ(taken[1].message.alert().id(), 9u);
  EXPECT_EQ(taken[2].message.alert().id(), 10u);
}

}  // namespace
}  // namespace posewatch
