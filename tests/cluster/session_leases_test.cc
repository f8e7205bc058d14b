#include "server/cluster/session_leases.h"

#include <nats/nats.h>

#include <chrono>
#include <functional>
#include <thread>

#include <gtest/gtest.h>

#include "tests/support/nats_server.h"
#include "tests/support/test_paths.h"

namespace posewatch {
namespace {

// Asks until DONE, every 50 ms, for up to SECONDS; returns DONE().
bool Eventually(const std::function<bool()>& done, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done() && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return done();
}

// Two servers of a cluster, each with its own connection and leases.
class SessionLeasesTest : public ::testing::Test {
 protected:
  SessionLeasesTest() : nats_(scratch_.path() / "nats") {}
  void SetUp() override { ASSERT_TRUE(nats_.Start()); }
  struct Server {
    std::unique_ptr<NatsConnection> connection;
    std::unique_ptr<SessionLeases> leases;
  };
  Server Start(const std::string& name) {
    Server s;
    Result<std::unique_ptr<NatsConnection>> nc = NatsConnection::Connect({nats_.url()});
    EXPECT_TRUE(nc) << nc.error().message;
    if (!nc) return s;
    s.connection = std::move(*nc);
    LeaseOptions o;
    o.owner = name;
    o.lease_seconds = 1;
    o.renew_seconds = 0.2;
    o.keep_seconds = 1.5;
    Result<std::unique_ptr<SessionLeases>> l = SessionLeases::Create(*s.connection, o);
    EXPECT_TRUE(l) << l.error().message;
    if (l) s.leases = std::move(*l);
    return s;
  }

  testing::ScratchDir scratch_;
  testing::NatsServer nats_;
};

TEST_F(SessionLeasesTest, OneServerOwnsASessionAndAnotherOnlyOnceItIsGone) {
  Server a = Start("server-a"), b = Start("server-b");
  ASSERT_TRUE(a.leases && b.leases);
  EXPECT_FALSE(a.leases->Holds("bed.12"));  // asked for: taken on the leases' thread
  EXPECT_FALSE(a.leases->Holds(".bed"));    // no key may start with a dot: encoded
  ASSERT_TRUE(Eventually([&] { return a.leases->Holds(".bed"); }, 2));
  ASSERT_TRUE(Eventually([&] { return a.leases->Holds("bed.12"); }, 2));
  // B asks for longer than a lease lasts; A, still asked (its node is
  // there), renews it, and B never gets it.
  EXPECT_FALSE(Eventually(
      [&] {
        a.leases->Holds("bed.12");
        return b.leases->Holds("bed.12");
      },
      2));
  EXPECT_EQ(b.leases->Owner("bed.12"), "server-a");
  EXPECT_TRUE(a.leases->Holds("bed.12"));
  EXPECT_TRUE(a.leases->Lost().empty());
  // Another session is B's to take.
  EXPECT_TRUE(Eventually([&] { return b.leases->Holds("bed-13"); }, 2));
  // A session no longer asked for (its node went elsewhere) is let go.
  Server c = Start("server-c");
  EXPECT_TRUE(Eventually([&] { return c.leases->Holds("bed-13"); }, 3));
  // A dies: B owns the session within a lease and a renewal.
  a.leases.reset();
  const auto died = std::chrono::steady_clock::now();
  ASSERT_TRUE(Eventually([&] { return b.leases->Holds("bed.12"); }, 5));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - died).count(), 3.0);
  EXPECT_EQ(b.leases->Owner("bed.12"), "server-b");
}

TEST_F(SessionLeasesTest, ALeaseTakenOverIsReportedLost) {
  Server a = Start("server-a");
  ASSERT_TRUE(a.leases);
  ASSERT_TRUE(Eventually([&] { return a.leases->Holds("bed-12"); }, 2));
  // Another writer of the bucket (an owner that wrongly believed it free).
  natsConnection* nc = nullptr;
  jsCtx* js = nullptr;
  kvStore* kv = nullptr;
  uint64_t revision = 0;
  ASSERT_EQ(natsConnection_ConnectTo(&nc, nats_.url().c_str()), NATS_OK);
  ASSERT_EQ(natsConnection_JetStream(&js, nc, nullptr), NATS_OK);
  ASSERT_EQ(js_KeyValue(&kv, js, "pw_owners"), NATS_OK);
  ASSERT_EQ(kvStore_PutString(&revision, kv, "bed-12", "intruder"), NATS_OK);
  std::vector<std::string> lost;
  ASSERT_TRUE(Eventually(
      [&] {
        a.leases->Holds("bed-12");
        for (std::string& s : a.leases->Lost()) lost.push_back(std::move(s));
        return !lost.empty();
      },
      2));
  EXPECT_EQ(lost, std::vector<std::string>{"bed-12"});
  EXPECT_FALSE(a.leases->Holds("bed-12"));
  kvStore_Destroy(kv);
  jsCtx_Destroy(js);
  natsConnection_Destroy(nc);
}

// NATS away for longer than a lease: no new capture link is taken on it,
// but the session is not given up (its node's one link is here, so at no
// other server), and once NATS answers the lease is taken back.
TEST_F(SessionLeasesTest, ALeaseNotRenewedInTimeLapsesAndIsTakenBackNotLost) {
  Server a = Start("server-a");
  ASSERT_TRUE(a.leases);
  ASSERT_TRUE(Eventually([&] { return a.leases->Holds("bed-12"); }, 2));
  nats_.Freeze();
  EXPECT_TRUE(Eventually([&] { return !a.leases->Holds("bed-12"); }, 3)) << "it lapsed";
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  nats_.Thaw();
  EXPECT_TRUE(Eventually([&] { return a.leases->Holds("bed-12"); }, 5)) << "taken back";
  EXPECT_TRUE(a.leases->Lost().empty());
}

TEST_F(SessionLeasesTest, ServersMustAgreeOnTheLease) {
  Server a = Start("server-a");
  ASSERT_TRUE(a.leases);
  LeaseOptions other;
  other.owner = "server-b";
  other.lease_seconds = 7;
  Result<std::unique_ptr<SessionLeases>> refused = SessionLeases::Create(*a.connection, other);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("--nats-lease"), std::string::npos)
      << refused.error().message;
  other.lease_seconds = 2;  // fewer than three renewals
  EXPECT_FALSE(SessionLeases::Create(*a.connection, other));
}

}  // namespace
}  // namespace posewatch
