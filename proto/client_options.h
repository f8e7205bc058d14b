#pragma once
// The command-line options every client of the server shares (posewatch-capture,
// posewatch-viewer): how to verify the server, and where the token is.
// Header-only, for the tools that link CLI11.

#include <string>

#include <CLI/CLI.hpp>

#include "proto/client_token.h"
#include "proto/tls_config.h"

namespace posewatch {

inline void AddClientOptions(CLI::App& app, ClientTlsOptions* tls, std::string* token_file) {
  app.add_option("--ca", tls->ca_file, "PEM CA certificate that signed the server's");
  app.add_option("--pin", tls->pin_sha256, "or: the server certificate's SHA-256 fingerprint");
  app.add_flag("--insecure-loopback", tls->insecure_loopback,
               "no TLS: only to a server on this machine (127.0.0.1)");
  app.add_option(
      "--token-file", *token_file,
      std::string("file holding the token (owner-only; else $") + kTokenEnvironment + ")");
}

}  // namespace posewatch
