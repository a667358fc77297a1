// SPDX-License-Identifier: Apache-2.0
// mvhsid's access options: --tls-cert, --tls-key, --tls-client-ca, --tokens, --audit-log. Each overrides its
// server.* config key; relative paths in the config file are relative to the file's directory.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>

#include "daemon/config/daemon_config.h"

namespace mvhsi::daemon {

struct ServerAccessOptions {
  std::string tls_cert, tls_key, tls_client_ca, tokens, audit_log;
};

void addServerAccessOptions(CLI::App& app, ServerAccessOptions& options);

// The command line over the config; config paths made absolute from `config_dir`; an unset audit log
// becomes <data_root>/audit.log.
void applyServerAccessOptions(const ServerAccessOptions& options, const std::filesystem::path& config_dir,
                              const std::filesystem::path& data_root, ServerConfig& server);

}  // namespace mvhsi::daemon
