// SPDX-License-Identifier: Apache-2.0
// How mvhsictl proves who it is to mvhsid (docs/security.md): TLS with the lab CA (--tls-ca), a client
// certificate for mutual TLS (--tls-cert/--tls-key) and a bearer token read from a file (--token-file), each
// also from an environment variable. Plaintext when none is given (a loopback mvhsid without auth).
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

namespace mvhsi::ctl {

struct AccessOptions {
  std::string tls_ca, tls_cert, tls_key, token_file;
};

// The MVHSI_TLS_CA, MVHSI_TLS_CERT, MVHSI_TLS_KEY and MVHSI_TOKEN_FILE defaults.
AccessOptions accessFromEnvironment();

struct Access {
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  std::string token;  // "" = none
  std::string error;  // not "": what is missing or unreadable (the options are unusable)
};

// Reads the files. The error names the option (and its variable) that is missing or whose file is wrong.
Access loadAccess(const AccessOptions& options);

}  // namespace mvhsi::ctl
