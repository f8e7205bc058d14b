#pragma once
// Two framed sockets joined over TCP on loopback, the way the server and a
// peer are: the server's end and the peer's, which keeps what it is sent.

#include <chrono>
#include <functional>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "proto/framed_socket.h"

namespace posewatch::testing {

struct LoopbackLink {
  std::shared_ptr<FramedSocket> server_end, peer_end;
  std::vector<wire::Envelope> got;  // what reached the peer
  bool peer_closed = false;

  // QUEUE: how many messages the server's end holds for a peer that is not
  // reading. ON_SERVER_CLOSE: what the server does when its end closes.
  explicit LoopbackLink(asio::io_context& io, size_t queue = 64,
                        std::function<void(FramedSocket*)> on_server_close = {}) {
    asio::ip::tcp::acceptor acceptor(io, {asio::ip::make_address("127.0.0.1"), 0});
    asio::ip::tcp::socket client(io);
    client.connect(acceptor.local_endpoint());
    asio::ip::tcp::socket served = acceptor.accept();
    server_end = std::make_shared<FramedSocket>(PlainStream(std::move(served)), queue);
    peer_end = std::make_shared<FramedSocket>(PlainStream(std::move(client)), 1024);
    server_end->Start([](const wire::Envelope&) {},
                      [end = server_end.get(), on_server_close](const std::string&) {
                        if (on_server_close) on_server_close(end);
                      });
    peer_end->Start([this](const wire::Envelope& e) { got.push_back(e); },
                    [this](const std::string&) { peer_closed = true; });
  }
  // Closed, so that no handler of theirs runs once this is gone.
  ~LoopbackLink() {
    server_end->Close("the test is over");
    peer_end->Close("the test is over");
  }
  LoopbackLink(const LoopbackLink&) = delete;
  LoopbackLink& operator=(const LoopbackLink&) = delete;
};

// Runs IO until DONE (or 5 s); returns DONE().
template <class Done>
bool RunUntil(asio::io_context& io, Done done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!done() && std::chrono::steady_clock::now() < end) {
    if (io.stopped()) io.restart();  // it ran out of work: posts from other threads may come
    io.run_for(std::chrono::milliseconds(5));
  }
  return done();
}

}  // namespace posewatch::testing
