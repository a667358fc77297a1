// SPDX-License-Identifier: Apache-2.0
#include "daemon/auth/server_options.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;

void addServerAccessOptions(CLI::App& app, ServerAccessOptions& o) {
  app.add_option("--tls-cert", o.tls_cert, "Server certificate (PEM); needed for a non-loopback --listen");
  app.add_option("--tls-key", o.tls_key,
                 "The server certificate's private key (PEM, unencrypted, mode 0600)");
  app.add_option("--tls-client-ca", o.tls_client_ca,
                 "Require client certificates signed by this CA (mutual TLS; PEM)");
  app.add_option("--tokens", o.tokens,
                 "Bearer tokens file (mvhsid token add); every RPC but health then needs a token");
  app.add_option("--audit-log", o.audit_log, "Hash-chained audit trail (default <data>/audit.log)");
}

void applyServerAccessOptions(const ServerAccessOptions& o, const fs::path& config_dir,
                              const fs::path& data_root, ServerConfig& s) {
  const auto pick = [&](const std::string& option, fs::path& key) {
    if (!option.empty())
      key = fs::absolute(option);
    else if (!key.empty() && key.is_relative())
      key = fs::absolute(config_dir / key);
    key = key.lexically_normal();
  };
  pick(o.tls_cert, s.tls_cert);
  pick(o.tls_key, s.tls_key);
  pick(o.tls_client_ca, s.tls_client_ca);
  pick(o.tokens, s.tokens);
  pick(o.audit_log, s.audit_log);
  if (s.audit_log.empty()) s.audit_log = (data_root / "audit.log").lexically_normal();
}

}  // namespace mvhsi::daemon
