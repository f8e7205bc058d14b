#pragma once
// TLS set-up for both ends. The server presents a certificate (PEM chain
// and key); a client verifies it against a CA certificate and the host name
// it connected to, or against a pinned SHA-256 fingerprint of the server's
// certificate (a pin, when given, is all that is checked), and refuses
// otherwise. No renegotiation. TLS 1.2 at least. Plaintext exists
// only on loopback, when asked for by name (--insecure-loopback).

#include <memory>
#include <string>

#include <asio/ssl.hpp>

#include "common/util/result.h"
#include "proto/framed_socket.h"

namespace posewatch {

Result<std::shared_ptr<asio::ssl::context>> ServerTlsContext(const std::string& cert_file,
                                                             const std::string& key_file);

struct ClientTlsOptions {
  std::string ca_file;     // PEM: the CA that signed the server's certificate
  std::string pin_sha256;  // or: the server certificate's SHA-256, hex (colons allowed)
  bool insecure_loopback = false;
};
// The client's context for SERVER; null (plaintext) only with
// insecure_loopback and a loopback SERVER, an error otherwise.
Result<std::shared_ptr<asio::ssl::context>> ClientTlsContext(const ClientTlsOptions& options,
                                                             const HostPort& server);

// 127.0.0.0/8, ::1 or "localhost".
bool IsLoopback(const std::string& host);

// The SHA-256 of a PEM certificate's DER form, lowercase hex, as --pin takes it.
Result<std::string> CertificateFingerprint(const std::string& pem_file);

}  // namespace posewatch
