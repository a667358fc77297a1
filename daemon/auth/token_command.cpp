// SPDX-License-Identifier: Apache-2.0
#include "daemon/auth/token_command.h"

#include <chrono>
#include <iostream>

#include "core/capture/manifest.h"
#include "daemon/auth/token_store.h"

namespace mvhsi::daemon {

void addTokenCommand(CLI::App& app, TokenCommand& cmd) {
  cmd.token =
      app.add_subcommand("token", "Manage the bearer tokens clients authenticate with (--tokens FILE)");
  cmd.token->require_subcommand(1);
  const auto tokensOption = [&cmd](CLI::App* sub) {
    sub->add_option("--tokens", cmd.tokens, "The tokens file mvhsid is started with (created mode 0600)")
        ->required();
  };
  cmd.add = cmd.token->add_subcommand("add", "Make a token for NAME; prints it once, as the last line");
  cmd.add->add_option("name", cmd.name, "A pseudonymous handle (tech-07), not a person's name")->required();
  cmd.add->add_option("--role", cmd.role, "viewer, operator or admin (docs/security.md)")
      ->required()
      ->check(CLI::IsMember({"viewer", "operator", "admin"}));
  tokensOption(cmd.add);
  cmd.list = cmd.token->add_subcommand("list", "The tokens' names, roles and dates (never the tokens)");
  tokensOption(cmd.list);
  cmd.revoke =
      cmd.token->add_subcommand("revoke", "Remove NAME's token (a running mvhsid refuses it at once)");
  cmd.revoke->add_option("name", cmd.name, "The token's name")->required();
  tokensOption(cmd.revoke);
}

int runTokenCommand(const TokenCommand& cmd) {
  const auto failed = [](const Status& st) {
    std::cerr << "mvhsid token: " << messageOf(st) << "\n";
    return 1;
  };
  if (cmd.add->parsed()) {
    auto role = parseRole(cmd.role);
    if (!role.ok()) return failed(role.status());
    auto token = addToken(cmd.tokens, cmd.name, *role, capture::formatUtc(std::chrono::system_clock::now()));
    if (!token.ok()) return failed(token.status());
    std::cout << "token for '" << cmd.name << "' (" << cmd.role << ") added to " << cmd.tokens
              << ". It is shown only now: give it to its holder (mvhsictl --token-file FILE).\n"
              << *token << "\n";
    return 0;
  }
  if (cmd.list->parsed()) {
    auto entries = loadTokensFile(cmd.tokens);
    if (!entries.ok()) return failed(entries.status());
    for (const auto& e : *entries)
      std::cout << fmt::format("{:<24} {:<9} {}\n", e.name, toString(e.role), e.created);
    return 0;
  }
  if (Status st = revokeToken(cmd.tokens, cmd.name); !st.ok()) return failed(st);
  std::cout << "token of '" << cmd.name << "' revoked in " << cmd.tokens << "\n";
  return 0;
}

}  // namespace mvhsi::daemon
