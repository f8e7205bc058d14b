#include "proto/client_connection.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace posewatch {
namespace {

// A server on a free local port that takes every connection and lets the
// test decide what happens to it.
struct FakeServer {
  asio::io_context& io;
  asio::ip::tcp::acceptor acceptor{io, {asio::ip::address_v4::loopback(), 0}};
  std::vector<std::shared_ptr<FramedSocket>> peers;
  std::vector<std::string> hellos;  // client names, in arrival order
  std::function<void(FramedSocket&)> on_hello;

  explicit FakeServer(asio::io_context& context) : io(context) { Accept(); }
  HostPort address() const {
    return {"127.0.0.1", std::to_string(acceptor.local_endpoint().port())};
  }
  void Accept() {
    acceptor.async_accept([this](std::error_code ec, asio::ip::tcp::socket s) {
      if (ec) return;
      auto peer = std::make_shared<FramedSocket>(std::move(s), 64);
      peers.push_back(peer);
      peer->Start(
          [this, p = peer.get()](const wire::Envelope& m) {
            if (m.has_hello()) {
              hellos.push_back(m.hello().client_name());
              if (on_hello) on_hello(*p);
            }
          },
          [](const std::string&) {});
      Accept();
    });
  }
};

wire::Envelope Hello() {
  wire::Envelope e;
  e.mutable_hello()->set_client_name("test");
  return e;
}

void RunUntil(asio::io_context& io, const std::function<bool()>& done, double seconds = 5) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done() && std::chrono::steady_clock::now() < end)
    io.run_for(std::chrono::milliseconds(10));
}

TEST(ClientConnection, SaysHelloAndComesBackAfterTheServerDropsIt) {
  asio::io_context io;
  FakeServer server(io);
  server.on_hello = [&](FramedSocket& peer) {
    if (server.hellos.size() == 1) peer.Close("test drops the first connection");
  };
  std::vector<std::string> downs;
  ClientConnection link(
      io, {server.address(), 0.05, 0, 0.1}, Hello, [](const wire::Envelope&) {},
      [&](const std::string& why, double retry_in) {
        downs.push_back(why);
        EXPECT_GT(retry_in, 0);
        return true;
      });
  link.Start();
  RunUntil(io, [&] { return server.hellos.size() >= 2; });
  EXPECT_EQ(server.hellos.size(), 2u);
  EXPECT_EQ(link.connections(), 2);
  ASSERT_EQ(downs.size(), 1u);
  EXPECT_EQ(downs[0].rfind("link lost: ", 0), 0u) << downs[0];
  EXPECT_NE(link.socket(), nullptr);
}

TEST(ClientConnection, StaysDownWhenTheOwnerSaysSo) {
  asio::io_context io;
  FakeServer server(io);
  server.on_hello = [](FramedSocket& peer) { peer.Close("refused"); };
  int downs = 0;
  ClientConnection link(
      io, {server.address(), 0.05, 0, 0.05}, Hello, [](const wire::Envelope&) {},
      [&](const std::string&, double) {
        ++downs;
        return false;
      });
  link.Start();
  RunUntil(io, [&] { return downs > 0; });
  RunUntil(
      io, [] { return false; }, 0.5);  // longer than any back-off
  EXPECT_EQ(downs, 1);
  EXPECT_EQ(server.hellos.size(), 1u);
  EXPECT_EQ(link.socket(), nullptr);
}

TEST(ClientConnection, ASilentServerIsDroppedOnceWelcomed) {
  asio::io_context io;
  FakeServer server(io);
  std::vector<std::string> downs;
  std::unique_ptr<ClientConnection> link;
  link = std::make_unique<ClientConnection>(
      io, ClientOptions{server.address(), 0.05, 0.3, 0.05}, Hello,
      [&](const wire::Envelope& m) {
        if (m.has_welcome()) link->Welcomed();
      },
      [&](const std::string& why, double) {
        downs.push_back(why);
        return true;
      });
  // Welcomes, then never says another word (heartbeats go unanswered).
  server.on_hello = [](FramedSocket& peer) {
    wire::Envelope w;
    w.mutable_welcome();
    peer.Send(w);
  };
  link->Start();
  RunUntil(io, [&] { return server.hellos.size() >= 2; });
  ASSERT_GE(downs.size(), 1u);
  EXPECT_EQ(downs[0], "no word from the server for 0.3 s");
  EXPECT_EQ(server.hellos.size(), 2u);
}

TEST(ClientConnection, NoServerIsReportedAndRetried) {
  asio::io_context io;
  std::string port;
  {
    FakeServer gone(io);  // a port that was free a moment ago
    port = gone.address().port;
  }
  std::vector<std::string> downs;
  ClientConnection link(
      io, {{"127.0.0.1", port}, 0.05, 0, 0.05}, Hello, [](const wire::Envelope&) {},
      [&](const std::string& why, double) {
        downs.push_back(why);
        return true;
      });
  link.Start();
  RunUntil(io, [&] { return downs.size() >= 2; });
  ASSERT_GE(downs.size(), 2u);
  EXPECT_EQ(downs[0].rfind("cannot connect: ", 0), 0u) << downs[0];
  EXPECT_EQ(link.connections(), 0);
}

}  // namespace
}  // namespace posewatch
