#include "proto/framed_socket.h"

#include <gtest/gtest.h>

#include "tests/support/loopback_link.h"

namespace posewatch {
namespace {

// Messages that wait together go out in shared writes: each still arrives
// whole, once, in order, a big one (more than a write holds) included.
TEST(FramedSocket, MessagesQueuedTogetherArriveWholeAndInOrder) {
  asio::io_context io;
  testing::LoopbackLink link(io, /*queue=*/4096);
  constexpr int kMessages = 2000;
  for (int i = 0; i < kMessages; ++i) {
    wire::Envelope e;
    if (i % 500 == 250) {
      e.mutable_error()->set_message(std::string(100'000, static_cast<char>('a' + i % 26)));
    } else {
      e.mutable_pose()->set_sequence(static_cast<uint64_t>(i));
    }
    link.server_end->Send(e, /*droppable=*/false);
  }
  EXPECT_EQ(link.server_end->queued(), static_cast<size_t>(kMessages));
  ASSERT_TRUE(testing::RunUntil(io, [&] { return link.got.size() >= kMessages; }));
  ASSERT_EQ(link.got.size(), static_cast<size_t>(kMessages));
  for (int i = 0; i < kMessages; ++i) {
    if (i % 500 == 250) {
      ASSERT_EQ(link.got[i].error().message().size(), 100'000u) << i;
      EXPECT_EQ(link.got[i].error().message()[99'999], static_cast<char>('a' + i % 26));
    } else {
      ASSERT_EQ(link.got[i].pose().sequence(), static_cast<uint64_t>(i)) << i;
    }
  }
  EXPECT_EQ(link.server_end->queued(), 0u);
  EXPECT_TRUE(link.server_end->open());
}

}  // namespace
}  // namespace posewatch
