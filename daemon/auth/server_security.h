// SPDX-License-Identifier: Apache-2.0
// How mvhsid's port is protected. Loopback without credentials: plaintext, as before. Any other address:
// TLS (server certificate and key from files) and client authentication (tokens and/or client certificates
// verified against a CA), or mvhsid does not start. Tokens on loopback without TLS: gRPC's local
// credentials, which accept only loopback peers and let the auth processor run.
#pragma once

#include <grpcpp/security/server_credentials.h>

#include <memory>
#include <string>

#include "daemon/auth/token_store.h"
#include "daemon/config/daemon_config.h"

namespace mvhsi::daemon {

// 127.0.0.0/8, [::1], localhost, unix: sockets.
bool isLoopbackListen(std::string_view listen);

// The combination of address, TLS files and tokens is allowed; the message names what is missing and why.
Status checkListenSecurity(const std::string& listen, const ServerConfig& config);

struct ServerSecurity {
  std::shared_ptr<grpc::ServerCredentials> credentials;
  std::unique_ptr<TokenStore> tokens;  // null without --tokens
  bool tls = false;
  bool client_certificates = false;
  bool authenticates() const { return tokens || client_certificates; }
  std::string describe() const;  // "TLS, client certificates, 3 tokens" for the log
};

// Checks the combination, then reads and checks the files: PEM that parses, a key that belongs to the
// certificate, private files (a world-readable key or tokens file is refused).
StatusOr<ServerSecurity> loadServerSecurity(const std::string& listen, const ServerConfig& config);

}  // namespace mvhsi::daemon
