#include "proto/client_connection.h"

#include <gtest/gtest.h>

#include "proto/tls_config.h"
#include "tests/support/test_paths.h"

#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

namespace posewatch {
namespace {

// A server on a free local port that takes every connection and lets the
// test decide what happens to it.
struct FakeServer {
  asio::io_context& io;
  asio::ip::tcp::acceptor acceptor;
  std::shared_ptr<asio::ssl::context> tls;  // null: plaintext
  std::vector<std::shared_ptr<FramedSocket>> peers;
  std::vector<std::string> hellos;  // client names, in arrival order
  std::function<void(FramedSocket&)> on_hello;

  explicit FakeServer(asio::io_context& context,
                      std::shared_ptr<asio::ssl::context> tls_context = {},
                      const char* host = "127.0.0.1")
      : io(context), acceptor(io, {asio::ip::make_address(host), 0}), tls(std::move(tls_context)) {
    Accept();
  }
  HostPort address() const {
    return {acceptor.local_endpoint().address().to_string(),
            std::to_string(acceptor.local_endpoint().port())};
  }
  void Accept() {
    acceptor.async_accept([this](std::error_code ec, asio::ip::tcp::socket s) {
      if (ec) return;
      auto peer = std::make_shared<FramedSocket>(
          tls ? TlsStream(std::move(s), tls, asio::ssl::stream_base::server)
              : PlainStream(std::move(s)),
          64);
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
      io, {{{server.address(), nullptr}}, 0.05, 0, 0.1}, Hello, [](const wire::Envelope&) {},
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
      io, {{{server.address(), nullptr}}, 0.05, 0, 0.05}, Hello, [](const wire::Envelope&) {},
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

TEST(ClientConnection, GoesOnToTheNextServerWhenOneIsGoneAndBackToItLater) {
  asio::io_context io;
  FakeServer first(io), second(io);
  const HostPort gone = first.address();
  first.acceptor.close();  // its machine died
  std::vector<std::string> downs;
  ClientConnection link(
      io, {{{gone, nullptr}, {second.address(), nullptr}}, 0.05, 0, 0.05}, Hello,
      [](const wire::Envelope&) {},
      [&](const std::string& why, double) {
        downs.push_back(why);
        return true;
      });
  link.Start();
  RunUntil(io, [&] { return second.hellos.size() == 1; });
  ASSERT_EQ(second.hellos.size(), 1u);
  ASSERT_GE(downs.size(), 1u);
  EXPECT_NE(downs[0].find("cannot connect to " + gone.host + ":" + gone.port), std::string::npos)
      << downs[0];
  EXPECT_EQ(link.server().address.port, second.address().port);
  // The second drops it too: the first is tried again (it is back, on its port).
  asio::ip::tcp::acceptor reopened(
      io, {asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(std::stoi(gone.port))});
  bool reconnected = false;
  reopened.async_accept([&](std::error_code ec, asio::ip::tcp::socket) { reconnected = !ec; });
  second.peers.back()->Close("the second server goes down");
  RunUntil(io, [&] { return reconnected; });
  EXPECT_TRUE(reconnected);
}

TEST(ClientConnection, ASilentServerIsDroppedOnceWelcomed) {
  asio::io_context io;
  FakeServer server(io);
  std::vector<std::string> downs;
  std::unique_ptr<ClientConnection> link;
  link = std::make_unique<ClientConnection>(
      io, ClientOptions{{{server.address(), nullptr}}, 0.05, 0.3, 0.05}, Hello,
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
      io, {{{{"127.0.0.1", port}, nullptr}}, 0.05, 0, 0.05}, Hello, [](const wire::Envelope&) {},
      [&](const std::string& why, double) {
        downs.push_back(why);
        return true;
      });
  link.Start();
  RunUntil(io, [&] { return downs.size() >= 2; });
  ASSERT_GE(downs.size(), 2u);
  EXPECT_EQ(downs[0].rfind("cannot connect to 127.0.0.1:" + port + ": ", 0), 0u) << downs[0];
  EXPECT_EQ(link.connections(), 0);
}

// TLS: a client verifies the server against the CA it was given (and the
// host name it dialled) or a pinned fingerprint, and says hello to nothing else.
class ClientConnectionTls : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(std::filesystem::temp_directory_path() /
                                     ("posewatch-tls-" + std::to_string(::getpid())));
    std::filesystem::remove_all(*dir_);
    fingerprint_ = new std::string(testing::MakeCertificates(*dir_ / "good"));
    testing::MakeCertificates(*dir_ / "other");  // a CA that signed nothing of this server's
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
    delete fingerprint_;
  }
  std::shared_ptr<asio::ssl::context> ServerContext() {
    Result<std::shared_ptr<asio::ssl::context>> c = ServerTlsContext(
        (*dir_ / "good/server.pem").string(), (*dir_ / "good/server.key").string());
    EXPECT_TRUE(c) << c.error().message;
    return c ? *c : nullptr;
  }
  // Connects with CLIENT to a TLS server on HOST: the hellos it got, and why the link went down.
  std::pair<size_t, std::vector<std::string>> Try(const ClientTlsOptions& client,
                                                  const char* host = "127.0.0.1") {
    asio::io_context io;
    FakeServer server(io, ServerContext(), host);
    Result<std::shared_ptr<asio::ssl::context>> ctx = ClientTlsContext(client, server.address());
    EXPECT_TRUE(ctx) << ctx.error().message;
    std::vector<std::string> downs;
    ClientConnection link(
        io, {{{server.address(), ctx ? *ctx : nullptr}}, 0.05, 0, 0.05}, Hello,
        [](const wire::Envelope&) {},
        [&](const std::string& why, double) {
          downs.push_back(why);
          return downs.size() < 2;
        });
    link.Start();
    RunUntil(io, [&] { return !server.hellos.empty() || downs.size() >= 2; });
    return {server.hellos.size(), downs};
  }
  static std::filesystem::path* dir_;
  static std::string* fingerprint_;
};
std::filesystem::path* ClientConnectionTls::dir_ = nullptr;
std::string* ClientConnectionTls::fingerprint_ = nullptr;

TEST_F(ClientConnectionTls, TheRightCaOrPinGetsThrough) {
  EXPECT_EQ(Try({(*dir_ / "good/ca.pem").string(), "", false}).first, 1u);
  EXPECT_EQ(Try({"", *fingerprint_, false}).first, 1u);
  // Pins are taken as `openssl x509 -fingerprint` prints them, too.
  std::string colons;
  for (size_t i = 0; i < fingerprint_->size(); i += 2) {
    colons += (i ? ":" : "") + fingerprint_->substr(i, 2);
  }
  EXPECT_EQ(Try({"", "SHA256:" + colons, false}).first, 1u);
}

TEST_F(ClientConnectionTls, AnyOtherServerIsRefusedBeforeTheHello) {
  auto refused = [&](const ClientTlsOptions& o, const char* host = "127.0.0.1") {
    auto [hellos, downs] = Try(o, host);
    EXPECT_EQ(hellos, 0u);
    ASSERT_FALSE(downs.empty());
    EXPECT_NE(downs[0].find("handshake"), std::string::npos) << downs[0];
  };
  refused({(*dir_ / "other/ca.pem").string(), "", false});              // another CA
  refused({"", std::string(64, 'a'), false});                           // another pin
  refused({(*dir_ / "good/ca.pem").string(), "", false}, "127.0.0.2");  // not its name
}

TEST_F(ClientConnectionTls, PlaintextOnlyOnLoopbackAndOnlyWhenAskedFor) {
  EXPECT_FALSE(ClientTlsContext({}, {"127.0.0.1", "1"}));
  Result<std::shared_ptr<asio::ssl::context>> loop =
      ClientTlsContext({"", "", true}, {"127.0.0.1", "1"});
  ASSERT_TRUE(loop);
  EXPECT_EQ(*loop, nullptr);
  Result<std::shared_ptr<asio::ssl::context>> far =
      ClientTlsContext({"", "", true}, {"clinic.example", "1"});
  ASSERT_FALSE(far);
  EXPECT_NE(far.error().message.find("not a loopback"), std::string::npos);
  EXPECT_FALSE(ClientTlsContext({"", "abc", false}, {"127.0.0.1", "1"}));
  EXPECT_FALSE(ClientTlsContext({"/nonexistent/ca.pem", "", false}, {"127.0.0.1", "1"}));
  EXPECT_FALSE(ServerTlsContext((*dir_ / "good/server.pem").string(),
                                (*dir_ / "other/server.key").string()));
  // A plaintext client meets a TLS server: no hello is taken from it.
  asio::io_context io;
  FakeServer server(io, ServerContext());
  std::vector<std::string> downs;
  ClientConnection link(
      io, {{{server.address(), nullptr}}, 0.05, 0, 0.05}, Hello, [](const wire::Envelope&) {},
      [&](const std::string& why, double) {
        downs.push_back(why);
        return false;
      });
  link.Start();
  RunUntil(
      io, [&] { return !downs.empty(); }, 15);
  EXPECT_FALSE(downs.empty()) << "the link never went down";
  EXPECT_TRUE(server.hellos.empty());
}

}  // namespace
}  // namespace posewatch
