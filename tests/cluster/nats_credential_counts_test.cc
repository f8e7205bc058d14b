// The connections each credential holds, said over NATS between a
// cluster's servers: each counts the others', not its own; a server gone
// silent counts for none; anything else on the subject is refused.

#include "server/cluster/nats_credential_counts.h"

#include <nats/nats.h>

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "tests/support/test_paths.h"
#include "tests/support/two_relays.h"

namespace posewatch {
namespace {

class NatsCredentialCountsTest : public ::testing::Test {
 protected:
  NatsCredentialCountsTest() : nats_(scratch_.path() / "nats") {}
  void SetUp() override {
    ASSERT_NO_FATAL_FAILURE(nats_.Start());
    const auto to_log = [this](const std::string& line) {
      std::lock_guard lock(nats_.log_mutex);
      nats_.log.push_back(line);
    };
    for (auto [counts, connection, name] : {std::tuple{&a_, nats_.a_connection.get(), "server-a"},
                                            {&b_, nats_.b_connection.get(), "server-b"}}) {
      Result<std::unique_ptr<NatsCredentialCounts>> c =
          NatsCredentialCounts::Create(*connection, name, to_log);
      ASSERT_TRUE(c) << c.error().message;
      *counts = std::move(*c);
    }
    natsConnection_Flush(nats_.a_connection->get());
    natsConnection_Flush(nats_.b_connection->get());
  }
  // Waits until B counts N connections of CREDENTIAL elsewhere (or 3 s).
  bool BCounts(const std::string& credential, uint32_t n) {
    for (int i = 0; i < 300; ++i) {
      if (b_->Elsewhere(credential) == n) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  void PublishRaw(const std::string& data, const char* server) {
    PublishRawOn(nats_.a_connection->get(), data, server);
  }
  void PublishRawOn(natsConnection* nc, const std::string& data, const char* server) {
    natsMsg* msg = nullptr;
    ASSERT_EQ(natsMsg_Create(&msg, NatsCredentialCounts::kSubject, nullptr, data.data(),
                             static_cast<int>(data.size())),
              NATS_OK);
    if (server) natsMsgHeader_Set(msg, "pw-server", server);
    ASSERT_EQ(natsConnection_PublishMsg(nc, msg), NATS_OK);
    natsMsg_Destroy(msg);
    natsConnection_Flush(nc);
  }

  testing::ScratchDir scratch_;
  testing::TwoRelays nats_;  // its NATS, connections and log
  std::unique_ptr<NatsCredentialCounts> a_, b_;
};

TEST_F(NatsCredentialCountsTest, EachServerCountsTheOthersConnectionsNotItsOwn) {
  a_->Share({{"3f9a2b1c0d4e5f60", 10}, {"family-2", 1}});
  ASSERT_TRUE(BCounts("3f9a2b1c0d4e5f60", 10));
  EXPECT_EQ(b_->Elsewhere("family-2"), 1u);
  EXPECT_EQ(b_->Elsewhere("nobody"), 0u);
  // A message under A's own name (NATS does not echo A's own back to it).
  PublishRawOn(nats_.b_connection->get(), "3f9a2b1c0d4e5f60 5", "server-a");
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(a_->Elsewhere("3f9a2b1c0d4e5f60"), 0u) << "a server counted its own";
  EXPECT_EQ(a_->refused(), 0u);
  // What a server says replaces what it said before.
  a_->Share({{"3f9a2b1c0d4e5f60", 4}});
  ASSERT_TRUE(BCounts("3f9a2b1c0d4e5f60", 4));
  EXPECT_EQ(b_->Elsewhere("family-2"), 0u);
  // Another server's count adds to it.
  PublishRaw("3f9a2b1c0d4e5f60 3\n", "server-c");
  ASSERT_TRUE(BCounts("3f9a2b1c0d4e5f60", 7));
}

// More credentials than a message holds: the others count those it holds,
// not none (a message past the bound would be refused, or not sent, whole).
TEST_F(NatsCredentialCountsTest, MoreCountsThanAMessageHoldsAreCountedInPart) {
  std::map<std::string, uint32_t> many;
  for (int i = 0; i < 20'000; ++i) {
    const std::string n = std::to_string(i);
    many[std::string(60 - n.size(), 'c') + n] = 1;  // 60-byte ids: 1.26 MB of lines
  }
  a_->Share(many);
  ASSERT_TRUE(BCounts(many.begin()->first, 1)) << "none counted";
  EXPECT_EQ(b_->refused(), 0u);
  EXPECT_EQ(b_->Elsewhere(many.rbegin()->first), 0u) << "past what a message holds";
}

TEST_F(NatsCredentialCountsTest, AServerSilentForAFewSecondsCountsForNone) {
  a_->Share({{"3f9a2b1c0d4e5f60", 10}});
  ASSERT_TRUE(BCounts("3f9a2b1c0d4e5f60", 10));
  std::this_thread::sleep_for(std::chrono::duration<double>(CredentialCounts::kForgetSeconds));
  EXPECT_EQ(b_->Elsewhere("3f9a2b1c0d4e5f60"), 0u) << "a dead server's connections still counted";
}

TEST_F(NatsCredentialCountsTest, WhatIsNoCountOfANamedServerIsRefusedAndLogged) {
  a_->Share({{"3f9a2b1c0d4e5f60", 2}});
  ASSERT_TRUE(BCounts("3f9a2b1c0d4e5f60", 2));
  const std::string long_name(129, 's');
  const std::vector<std::pair<std::string, const char*>> bad = {
      {"3f9a2b1c0d4e5f60 9\n", nullptr},                         // no server
      {"3f9a2b1c0d4e5f60 nine\n", "server-a"},                   // not a number
      {"3f9a2b1c0d4e5f60 -1\n", "server-a"},                     // not a count
      {"3f9a2b1c0d4e5f60 4000000000\n", "server-a"},             // more than any server holds
      {"3f9a2b1c0d4e5f60\n", "server-a"},                        // no count
      {std::string(65, 'x') + " 1\n", "server-a"},               // an id too long
      {"bad/id 1\n", "server-a"},                                // not an id
      {"3f9a2b1c0d4e5f60 1\n3f9a2b1c0d4e5f60 1\n", "server-a"},  // twice
      {"3f9a2b1c0d4e5f60 1\r\n", "server-a"},                    // CRLF
      {"3f9a2b1c0d4e5f60 +1\n", "server-a"},                     // a sign
      {" 3f9a2b1c0d4e5f60 1\n", "server-a"},                     // a space before
      {"3f9a2b1c0d4e5f60 1\n\nx 1\n", "server-a"},               // an empty line
      {"3f9a2b1c0d4e5f60 1\n", long_name.c_str()},               // a name too long
  };
  for (const auto& [data, server] : bad) PublishRaw(data, server);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(b_->refused(), bad.size());
  EXPECT_EQ(b_->Elsewhere("3f9a2b1c0d4e5f60"), 2u) << "a refused message changed the count";
  const std::vector<std::string> log = nats_.Log();
  ASSERT_FALSE(log.empty());
  EXPECT_NE(log[0].find("pw.conns"), std::string::npos) << log[0];
  EXPECT_NE(log[0].find("no server"), std::string::npos) << log[0];
  // The last line needs no newline.
  PublishRaw("3f9a2b1c0d4e5f60 3", "server-a");
  ASSERT_TRUE(BCounts("3f9a2b1c0d4e5f60", 3));
  // A server's own messages are not refused, nor counted.
  PublishRaw("3f9a2b1c0d4e5f60 5\n", "server-b");
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(b_->refused(), bad.size());
  EXPECT_EQ(b_->Elsewhere("3f9a2b1c0d4e5f60"), 3u);
}

TEST_F(NatsCredentialCountsTest, ANameOtherServersWouldRefuseIsAnError) {
  for (const std::string& name : {std::string(), std::string(129, 'n')}) {
    Result<std::unique_ptr<NatsCredentialCounts>> c =
        NatsCredentialCounts::Create(*nats_.a_connection, name, [](const std::string&) {});
    ASSERT_FALSE(c);
    EXPECT_NE(c.error().message.find("--nats-name"), std::string::npos) << c.error().message;
  }
}

}  // namespace
}  // namespace posewatch
