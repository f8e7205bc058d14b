#include "server/cluster/nats_relay.h"

#include <nats/nats.h>

#include <chrono>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/test_paths.h"
#include "tests/support/two_relays.h"

namespace posewatch {
namespace {

// What a feed delivered, as the test reads it.
struct Received {
  std::mutex mutex;
  std::vector<Relayed> got;
  std::function<void(Relayed)> Sink() {
    return [this](Relayed r) {
      std::lock_guard lock(mutex);
      got.push_back(std::move(r));
    };
  }
  size_t size() {
    std::lock_guard lock(mutex);
    return got.size();
  }
  // Waits up to SECONDS for N.
  bool Await(size_t n, double seconds = 5) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (size() < n && std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return size() >= n;
  }
};

class NatsRelayTest : public ::testing::Test {
 protected:
  NatsRelayTest() : relays_(scratch_.path() / "nats") {}
  void SetUp() override {
    ASSERT_NO_FATAL_FAILURE(relays_.Start());
    a_ = relays_.a.get();
    b_ = relays_.b.get();
  }
  // Everything published so far has reached the NATS server and come back.
  void Flush() {
    natsConnection_Flush(relays_.a_connection->get());
    natsConnection_Flush(relays_.b_connection->get());
  }
  // A raw message on SUBJECT from a publisher that is no posewatch server's
  // relay, with the headers given (none where null).
  void PublishRaw(const std::string& subject, const std::string& data, const char* by = nullptr,
                  const char* to = "server-b", const char* server = "intruder") {
    natsMsg* msg = nullptr;
    ASSERT_EQ(
        natsMsg_Create(&msg, subject.c_str(), nullptr, data.data(), static_cast<int>(data.size())),
        NATS_OK);
    if (by) natsMsgHeader_Set(msg, NatsRelay::kByHeader, by);
    if (to) natsMsgHeader_Set(msg, NatsRelay::kToHeader, to);
    if (server) natsMsgHeader_Set(msg, kServerHeader, server);
    ASSERT_EQ(natsConnection_PublishMsg(relays_.a_connection->get(), msg), NATS_OK);
    natsMsg_Destroy(msg);
  }
  static wire::Envelope Pose(uint64_t frame) {
    wire::Envelope e;
    e.mutable_pose()->set_sequence(frame);
    return e;
  }

  testing::ScratchDir scratch_;
  testing::TwoRelays relays_;
  NatsRelay* a_ = nullptr;
  NatsRelay* b_ = nullptr;
};

TEST_F(NatsRelayTest, ASessionsPosesStatusAndAlertsReachTheOtherServersNotItsOwn) {
  Received at_b, at_a;
  Result<std::unique_ptr<SessionRelay::Feed>> b_feed = b_->Follow("ward.3", at_b.Sink());
  Result<std::unique_ptr<SessionRelay::Feed>> a_feed = a_->Follow("ward.3", at_a.Sink());
  Result<std::unique_ptr<SessionRelay::Feed>> other = b_->Follow("ward-4", at_b.Sink());
  ASSERT_TRUE(b_feed && a_feed && other);
  Flush();  // the subscriptions are in place before anything is published

  a_->Publish("ward.3", Pose(41).SerializeAsString());
  wire::Envelope status;
  status.mutable_status()->set_capture_connected(true);
  a_->Publish("ward.3", status.SerializeAsString());
  wire::Envelope alert;
  alert.mutable_alert()->set_id(7);
  alert.mutable_alert()->set_kind("fall");
  a_->Publish("ward.3", alert.SerializeAsString());
  Flush();
  ASSERT_TRUE(at_b.Await(3));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_EQ(at_b.size(), 3u) << "only ward.3's, once each";
  EXPECT_EQ(at_b.got[0].message.pose().sequence(), 41u);
  EXPECT_TRUE(at_b.got[1].message.status().capture_connected());
  EXPECT_EQ(at_b.got[2].message.alert().kind(), "fall");
  for (const Relayed& r : at_b.got) {
    EXPECT_TRUE(r.by.empty());
    EXPECT_EQ(r.from, "server-a");
  }
  EXPECT_EQ(at_a.size(), 0u) << "a server's own messages do not come back to it";
  EXPECT_EQ(b_->refused(), 0u);
}

TEST_F(NatsRelayTest, AnAcknowledgementGoesToTheServerThatRaisedTheAlertOnlyWithWhoMadeIt) {
  Received at_a;
  Result<std::unique_ptr<SessionRelay::Feed>> feed = a_->Follow("ward-3", at_a.Sink());
  ASSERT_TRUE(feed);
  Flush();
  wire::AlertAck ack;
  ack.set_id(12);
  ack.set_close(true);
  EXPECT_TRUE(b_->Acknowledge("ward-3", "server-c", ack, "Nurse Jo"));  // another server's alert 12
  EXPECT_TRUE(b_->Acknowledge("ward-3", "server-a", ack, "Nurse Jo"));
  Flush();
  ASSERT_TRUE(at_a.Await(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_EQ(at_a.size(), 1u) << "server-c's is not server-a's to apply";
  EXPECT_EQ(at_a.got[0].by, "Nurse Jo");
  EXPECT_EQ(at_a.got[0].from, "server-b");
  EXPECT_EQ(at_a.got[0].message.alert_ack().id(), 12u);
  EXPECT_TRUE(at_a.got[0].message.alert_ack().close());
  EXPECT_EQ(a_->refused(), 0u);
}

TEST_F(NatsRelayTest, WhatARelayDoesNotCarryIsRefusedCountedAndLogged) {
  Received at_b;
  Result<std::unique_ptr<SessionRelay::Feed>> feed = b_->Follow("ward-3", at_b.Sink());
  ASSERT_TRUE(feed);
  Flush();
  PublishRaw("pw.out.ward-3", "\xff\xff\xff not protobuf");
  Flush();
  // The first is logged: the two subjects' messages may be delivered in any order.
  for (int i = 0; i < 500 && b_->refused() == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  wire::Envelope hello;
  hello.mutable_hello()->set_token("secret");
  std::string bytes;
  hello.SerializeToString(&bytes);
  PublishRaw("pw.out.ward-3", bytes);  // a kind viewers are never relayed
  wire::Envelope ack;
  ack.mutable_alert_ack()->set_id(3);
  ack.SerializeToString(&bytes);
  PublishRaw("pw.ack.ward-3", bytes);                                 // without who made it
  PublishRaw("pw.ack.ward-3", bytes, std::string(200, 'x').c_str());  // a name too long
  PublishRaw("pw.ack.ward-3", bytes, "Nurse Jo", nullptr);            // for no one
  Pose(1).SerializeToString(&bytes);
  PublishRaw("pw.ack.ward-3", bytes, "Nurse Jo");                 // a pose is no acknowledgement
  PublishRaw("pw.out.ward-3", bytes, nullptr, nullptr, nullptr);  // from no server
  PublishRaw("pw.out.ward-3", bytes);                             // relayed on pw.out
  Flush();
  ASSERT_TRUE(at_b.Await(1));
  // The two subjects are delivered on threads of their own: waited for, not slept on.
  for (int i = 0; i < 500 && b_->refused() < 7; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(b_->refused(), 7u);
  EXPECT_EQ(at_b.size(), 1u);
  EXPECT_TRUE(at_b.got[0].message.has_pose());
  EXPECT_EQ(at_b.got[0].from, "intruder");
  const std::vector<std::string> log = relays_.Log();
  ASSERT_FALSE(log.empty()) << "the first refusal is logged";
  EXPECT_NE(log[0].find("pw.out.ward-3"), std::string::npos) << log[0];
  EXPECT_NE(log[0].find("not a posewatch envelope"), std::string::npos) << log[0];
}

// The threads of this process.
size_t Threads() {
  size_t n = 0;
  for ([[maybe_unused]] const auto& t : std::filesystem::directory_iterator("/proc/self/task")) ++n;
  return n;
}

TEST_F(NatsRelayTest, FollowingManySessionsCostsAFewThreadsNotTwoEach) {
  const size_t before = Threads();
  constexpr int kSessions = 100;
  std::vector<Received> at_b(kSessions);
  std::vector<std::unique_ptr<SessionRelay::Feed>> feeds;
  for (int i = 0; i < kSessions; ++i) {
    Result<std::unique_ptr<SessionRelay::Feed>> feed =
        b_->Follow("ward-" + std::to_string(i + 1), at_b[i].Sink());
    ASSERT_TRUE(feed) << feed.error().message;
    feeds.push_back(std::move(*feed));
  }
  // The library's delivery pool (8 threads), not one per subscription (200).
  EXPECT_LE(Threads(), before + 8);
  Flush();
  for (int i = 0; i < kSessions; ++i) {
    a_->Publish("ward-" + std::to_string(i + 1), Pose(i).SerializeAsString());
  }
  Flush();
  for (int i = 0; i < kSessions; ++i) {
    ASSERT_TRUE(at_b[i].Await(1)) << "session " << i + 1;
    EXPECT_EQ(at_b[i].got[0].message.pose().sequence(), static_cast<uint64_t>(i));
  }
}

TEST_F(NatsRelayTest, NothingIsDeliveredOnceTheFeedIsGone) {
  Received at_b;
  Result<std::unique_ptr<SessionRelay::Feed>> feed = b_->Follow("ward-3", at_b.Sink());
  ASSERT_TRUE(feed);
  Flush();
  a_->Publish("ward-3", Pose(1).SerializeAsString());
  Flush();
  ASSERT_TRUE(at_b.Await(1));
  // Gone while poses keep coming: none is delivered after, none is running.
  std::thread publisher([&] {
    for (uint64_t f = 2; f < 2000; ++f) a_->Publish("ward-3", Pose(f).SerializeAsString());
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  feed->reset();
  const size_t at_reset = at_b.size();
  publisher.join();
  Flush();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(at_b.size(), at_reset);
}

}  // namespace
}  // namespace posewatch
