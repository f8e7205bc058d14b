#include "proto/byte_stream.h"

namespace posewatch {
namespace {

class Plain final : public ByteStream {
 public:
  explicit Plain(asio::ip::tcp::socket socket) : socket_(std::move(socket)) {}
  // Nothing to wait for: done at once, so a plain connection can be
  // answered (and refused) from the moment it is accepted.
  void AsyncHandshake(std::function<void(std::error_code)> done) override { done({}); }
  void AsyncReadSome(asio::mutable_buffer buffer, IoHandler done) override {
    socket_.async_read_some(buffer, std::move(done));
  }
  void AsyncWrite(asio::const_buffer buffer, IoHandler done) override {
    asio::async_write(socket_, buffer, std::move(done));
  }
  void Close() override {
    std::error_code ec;
    socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ec);
    socket_.close(ec);
  }
  asio::ip::tcp::socket& tcp() override { return socket_; }

 private:
  asio::ip::tcp::socket socket_;
};

class Tls final : public ByteStream {
 public:
  Tls(asio::ip::tcp::socket socket, std::shared_ptr<asio::ssl::context> context,
      asio::ssl::stream_base::handshake_type side, const std::string& host)
      : context_(std::move(context)), stream_(std::move(socket), *context_), side_(side) {
    // SNI, for a server that serves several names; never for an address.
    std::error_code ec;
    asio::ip::make_address(host, ec);
    if (!host.empty() && ec) SSL_set_tlsext_host_name(stream_.native_handle(), host.c_str());
  }
  void AsyncHandshake(std::function<void(std::error_code)> done) override {
    stream_.async_handshake(side_, std::move(done));
  }
  void AsyncReadSome(asio::mutable_buffer buffer, IoHandler done) override {
    stream_.async_read_some(buffer, std::move(done));
  }
  void AsyncWrite(asio::const_buffer buffer, IoHandler done) override {
    asio::async_write(stream_, buffer, std::move(done));
  }
  void Close() override {
    // No close_notify exchange: the framed protocol knows where messages end.
    std::error_code ec;
    stream_.lowest_layer().shutdown(asio::ip::tcp::socket::shutdown_both, ec);
    stream_.lowest_layer().close(ec);
  }
  asio::ip::tcp::socket& tcp() override { return stream_.next_layer(); }

 private:
  std::shared_ptr<asio::ssl::context> context_;
  asio::ssl::stream<asio::ip::tcp::socket> stream_;
  asio::ssl::stream_base::handshake_type side_;
};

}  // namespace

std::unique_ptr<ByteStream> PlainStream(asio::ip::tcp::socket socket) {
  return std::make_unique<Plain>(std::move(socket));
}

std::unique_ptr<ByteStream> TlsStream(asio::ip::tcp::socket socket,
                                      std::shared_ptr<asio::ssl::context> context,
                                      asio::ssl::stream_base::handshake_type side,
                                      const std::string& host) {
  return std::make_unique<Tls>(std::move(socket), std::move(context), side, host);
}

}  // namespace posewatch
