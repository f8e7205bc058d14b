#pragma once
// What FramedSocket reads and writes through: a plain TCP connection, or TLS
// (OpenSSL through asio::ssl) over one. The message code above it is the
// same for both; only how the connection is made differs.

#include <functional>
#include <memory>
#include <string>

#include <asio.hpp>
#include <asio/ssl.hpp>

namespace posewatch {

class ByteStream {
 public:
  using IoHandler = std::function<void(std::error_code, size_t)>;
  virtual ~ByteStream() = default;
  // TLS: the handshake (and the peer's verification); plain: DONE is
  // called before this returns.
  virtual void AsyncHandshake(std::function<void(std::error_code)> done) = 0;
  virtual void AsyncReadSome(asio::mutable_buffer buffer, IoHandler done) = 0;
  // Writes all of BUFFER.
  virtual void AsyncWrite(asio::const_buffer buffer, IoHandler done) = 0;
  virtual void Close() = 0;
  virtual asio::ip::tcp::socket& tcp() = 0;
};

std::unique_ptr<ByteStream> PlainStream(asio::ip::tcp::socket socket);
// CONTEXT is shared by every stream made with it. A client names the host
// it expects (for SNI; verification is set on the context).
std::unique_ptr<ByteStream> TlsStream(asio::ip::tcp::socket socket,
                                      std::shared_ptr<asio::ssl::context> context,
                                      asio::ssl::stream_base::handshake_type side,
                                      const std::string& host = "");

}  // namespace posewatch
