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

// A peer that stops reading: a write stays in flight, and what it holds
// cannot be dropped. The rest of the queue still takes the session's
// statuses, old poses making way for them.
TEST(FramedSocket, AStalledPeerLosesOldPosesAndStillTakesStatuses) {
  asio::io_context io;
  asio::ip::tcp::acceptor acceptor(io, {asio::ip::make_address("127.0.0.1"), 0});
  asio::ip::tcp::socket peer(io, asio::ip::tcp::v4());  // never reads
  peer.set_option(asio::socket_base::receive_buffer_size(4096));
  peer.connect(acceptor.local_endpoint());
  asio::ip::tcp::socket served = acceptor.accept();
  // Small buffers: a few KB in the kernel and the next write is stuck.
  served.set_option(asio::socket_base::send_buffer_size(4096));
  auto server = std::make_shared<FramedSocket>(PlainStream(std::move(served)), 64);
  bool closed = false;
  server->Start([](const wire::Envelope&) {}, [&](const std::string&) { closed = true; });
  wire::Envelope pose;
  for (int i = 0; i < 250; ++i) pose.mutable_pose()->add_rotations(0.5f);  // 1 KB, as poses are
  // A full queue of poses; the writes take what waits until one is stuck.
  for (int i = 0; i < 64; ++i) server->Send(pose, /*droppable=*/true);
  for (int i = 0; i < 20; ++i) io.poll();
  for (int i = 0; i < 64; ++i) server->Send(pose, /*droppable=*/true);
  for (int i = 0; i < 20; ++i) io.poll();
  ASSERT_GT(server->dropped(), 0u) << "the peer's buffers never filled";
  wire::Envelope status;
  status.mutable_status()->set_viewers(1);
  for (int s = 0; s < 40; ++s) {
    server->Send(status, /*droppable=*/false);
    for (int i = 0; i < 10; ++i) server->Send(pose, /*droppable=*/true);
    io.poll();
  }
  EXPECT_FALSE(closed);
  EXPECT_TRUE(server->open());
}

}  // namespace
}  // namespace posewatch
