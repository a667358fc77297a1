// SPDX-License-Identifier: Apache-2.0
// Who is calling: a bearer token's name and role, or a verified client certificate's subject (its OU names
// the role when there are no tokens). The auth processor uses it to let a call in or refuse it; the audit
// trail and the stream limits use it to name the caller.
#pragma once

#include <grpcpp/grpcpp.h>

#include <optional>
#include <string>
#include <string_view>

#include "daemon/auth/rpc_roles.h"
#include "daemon/auth/token_store.h"

namespace mvhsi::daemon {

struct Identity {
  std::string principal;     // token name, or certificate subject; "" = anonymous (no auth configured)
  std::optional<Role> role;  // std::nullopt: no auth configured, every RPC is open
  std::string certificate;   // the verified client certificate's subject, if any
};

// The verified client certificate's subject ("" without mutual TLS).
std::string certificateSubject(const grpc::AuthContext& auth);

// "CN=tech-07,OU=operator,O=Lab" (as gRPC reports it) → the roles among its OU values, lowest first.
std::optional<Role> roleFromSubject(std::string_view subject);

class Identifier {
 public:
  // `tokens` may be null (no --tokens); `client_certificates`: mutual TLS is on.
  Identifier(TokenStore* tokens, bool client_certificates)
      : tokens_(tokens), client_certificates_(client_certificates) {}

  bool enabled() const { return tokens_ || client_certificates_; }
  bool usesTokens() const { return tokens_ != nullptr; }

  // From the connection's auth context and the call's `authorization` metadata (if sent). UNAUTHENTICATED
  // when a needed token is missing, malformed or unknown; PERMISSION_DENIED for a certificate without a role.
  StatusOr<Identity> identify(const grpc::AuthContext& auth,
                              std::optional<std::string_view> authorization) const;
  // For a call the processor let in (handlers, the audit interceptor); anonymous when it cannot tell.
  Identity of(const grpc::ServerContextBase& ctx) const;

 private:
  TokenStore* tokens_;
  bool client_certificates_;
};

// "ipv4:10.1.2.3:51234" → "10.1.2.3", "ipv6:[::1]:5" → "[::1]"; anything else as it is.
std::string peerHost(std::string_view peer);

}  // namespace mvhsi::daemon
