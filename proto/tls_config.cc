#include "proto/tls_config.h"

#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <cctype>
#include <cstdio>

namespace posewatch {
namespace {

std::string Hex(const unsigned char* data, unsigned n) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned i = 0; i < n; ++i) {
    out += kHex[data[i] >> 4];
    out += kHex[data[i] & 15];
  }
  return out;
}

std::string Fingerprint(X509* cert) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned n = 0;
  if (X509_digest(cert, EVP_sha256(), md, &n) != 1) return "";
  return Hex(md, n);
}

std::string NormalisedPin(std::string pin) {
  std::string out;
  for (char c : pin) {
    if (c == ':') continue;
    out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  if (out.rfind("sha256", 0) == 0) out = out.substr(6);
  return out;
}

std::shared_ptr<asio::ssl::context> Context(asio::ssl::context::method method) {
  auto ctx = std::make_shared<asio::ssl::context>(method);
  ctx->set_options(asio::ssl::context::default_workarounds | asio::ssl::context::no_sslv2 |
                   asio::ssl::context::no_sslv3 | asio::ssl::context::no_tlsv1 |
                   asio::ssl::context::no_tlsv1_1 | asio::ssl::context::single_dh_use |
                   SSL_OP_NO_RENEGOTIATION);
  return ctx;
}

}  // namespace

bool IsLoopback(const std::string& host) {
  if (host == "localhost") return true;
  std::error_code ec;
  const asio::ip::address a = asio::ip::make_address(host, ec);
  return !ec && a.is_loopback();
}

Result<std::shared_ptr<asio::ssl::context>> ServerTlsContext(const std::string& cert_file,
                                                             const std::string& key_file) {
  auto ctx = Context(asio::ssl::context::tls_server);
  std::error_code ec;
  ctx->use_certificate_chain_file(cert_file, ec);
  if (ec) return Error{cert_file + ": not a PEM certificate chain (" + ec.message() + ")"};
  ctx->use_private_key_file(key_file, asio::ssl::context::pem, ec);
  if (ec) return Error{key_file + ": not a PEM private key (" + ec.message() + ")"};
  if (SSL_CTX_check_private_key(ctx->native_handle()) != 1) {
    return Error{key_file + ": does not match the certificate in " + cert_file};
  }
  return ctx;
}

Result<std::shared_ptr<asio::ssl::context>> ClientTlsContext(const ClientTlsOptions& o,
                                                             const HostPort& server) {
  if (o.ca_file.empty() && o.pin_sha256.empty()) {
    if (!o.insecure_loopback) {
      return Error{
          "no way to verify the server: give --ca FILE or --pin SHA256 (plaintext only "
          "with --insecure-loopback, on loopback)"};
    }
    if (!IsLoopback(server.host)) {
      return Error{"--insecure-loopback: " + server.host + " is not a loopback address"};
    }
    return std::shared_ptr<asio::ssl::context>();
  }
  auto ctx = Context(asio::ssl::context::tls_client);
  ctx->set_verify_mode(asio::ssl::verify_peer);
  std::error_code ec;
  if (!o.ca_file.empty()) {
    ctx->load_verify_file(o.ca_file, ec);
    if (ec) return Error{o.ca_file + ": not a PEM CA certificate (" + ec.message() + ")"};
  }
  const std::string pin = NormalisedPin(o.pin_sha256);
  if (!o.pin_sha256.empty() && pin.size() != 64) {
    return Error{"--pin: expected the 64 hex digits of a SHA-256 fingerprint"};
  }
  asio::ssl::host_name_verification by_name(server.host);
  ctx->set_verify_callback([pin, by_name](bool preverified, asio::ssl::verify_context& vc) mutable {
    X509_STORE_CTX* store = vc.native_handle();
    if (pin.empty()) return by_name(preverified, vc);
    // Pinned: the chain above does not matter, the server's own certificate does.
    if (X509_STORE_CTX_get_error_depth(store) > 0) return true;
    return Fingerprint(X509_STORE_CTX_get_current_cert(store)) == pin;
  });
  return ctx;
}

Result<std::string> CertificateFingerprint(const std::string& pem_file) {
  std::FILE* f = std::fopen(pem_file.c_str(), "r");
  if (!f) return Error{pem_file + ": cannot read"};
  X509* cert = PEM_read_X509(f, nullptr, nullptr, nullptr);
  std::fclose(f);
  if (!cert) return Error{pem_file + ": not a PEM certificate"};
  std::string fp = Fingerprint(cert);
  X509_free(cert);
  return fp;
}

}  // namespace posewatch
