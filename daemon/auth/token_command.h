// SPDX-License-Identifier: Apache-2.0
// `mvhsid token add NAME --role viewer|operator|admin --tokens FILE`, `mvhsid token list --tokens FILE`,
// `mvhsid token revoke NAME --tokens FILE` (docs/security.md). add prints the new token once, as the last
// line of its output; only its digest is kept.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

namespace mvhsi::daemon {

struct TokenCommand {
  CLI::App* token = nullptr;
  CLI::App* add = nullptr;
  CLI::App* list = nullptr;
  CLI::App* revoke = nullptr;
  std::string name, role, tokens;
};

// Registers `token` and its subcommands on mvhsid's command line.
void addTokenCommand(CLI::App& app, TokenCommand& cmd);
// After parsing, when `cmd.token->parsed()`: runs it; the exit code (0, 1 with the error on stderr).
int runTokenCommand(const TokenCommand& cmd);

}  // namespace mvhsi::daemon
