// SPDX-License-Identifier: Apache-2.0
// mvhsictl: command-line client of mvhsid (docs/api.md). Human-readable output by default, --json (proto3
// JSON mapping) for scripts. Global options go before or after the subcommand. Errors: one line on stderr,
// exit 1 (RPC error), 2 (usage), 3 (capture not complete, checksum mismatch).
#include <CLI/CLI.hpp>
#include <cstdlib>

#include "commands.inc"
#include "session.h"

int main(int argc, char** argv) {
  using namespace mvhsi::ctl;
  CLI::App app{"mvhsictl: control the mvhsi acquisition daemon (mvhsid)"};
  app.require_subcommand(1);
  // Subcommands inherit this: an option a subcommand does not know goes to mvhsictl's (`capture --json`).
  app.fallthrough();
  Session session;
  Globals& g = session.globals;
  if (const char* env = std::getenv("MVHSI_SERVER")) g.server = env;
  app.add_option("--server", g.server, "mvhsid address host:port (env MVHSI_SERVER)")->capture_default_str();
  app.add_flag("--json", g.json, "Machine-readable output (proto3 JSON, one object per line)");
  app.add_option("--timeout", g.timeout_s, "Seconds to wait for an answer (unary calls)")
      ->capture_default_str();
  g.access = accessFromEnvironment();
  app.add_option("--tls-ca", g.access.tls_ca, "CA certificate that signed mvhsid's (TLS; env MVHSI_TLS_CA)");
  app.add_option("--tls-cert", g.access.tls_cert, "Client certificate for mutual TLS (env MVHSI_TLS_CERT)");
  app.add_option("--tls-key", g.access.tls_key, "Its private key (env MVHSI_TLS_KEY)");
  app.add_option("--token-file", g.access.token_file,
                 "File holding a bearer token from `mvhsid token add` (env MVHSI_TOKEN_FILE)");
  registerAllCommands(app, session);
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    // Raised by a subcommand after it printed its error: exitWith(code).
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  return kExitOk;
}
