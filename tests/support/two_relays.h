#pragma once
// Two servers' session relays (server-a, server-b) on one nats-server of the
// test's, each on a connection of its own, logging to one list: what the
// relay tests share.

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "server/cluster/nats_relay.h"
#include "tests/support/nats_server.h"

namespace posewatch::testing {

struct TwoRelays {
  explicit TwoRelays(std::filesystem::path dir) : nats(std::move(dir)) {}
  // Starts NATS and connects both (call with ASSERT_NO_FATAL_FAILURE).
  void Start() {
    ASSERT_TRUE(nats.Start());
    for (auto* c : {&a_connection, &b_connection}) {
      Result<std::unique_ptr<NatsConnection>> nc = NatsConnection::Connect({nats.url()});
      ASSERT_TRUE(nc) << nc.error().message;
      *c = std::move(*nc);
    }
    auto to_log = [this](const std::string& line) {
      std::lock_guard lock(log_mutex);
      log.push_back(line);
    };
    a = std::make_unique<NatsRelay>(*a_connection, "server-a", to_log);
    b = std::make_unique<NatsRelay>(*b_connection, "server-b", to_log);
  }
  std::vector<std::string> Log() {
    std::lock_guard lock(log_mutex);
    return log;
  }

  NatsServer nats;
  std::unique_ptr<NatsConnection> a_connection, b_connection;
  std::unique_ptr<NatsRelay> a, b;
  std::mutex log_mutex;
  std::vector<std::string> log;
};

}  // namespace posewatch::testing
