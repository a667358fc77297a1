// SPDX-License-Identifier: Apache-2.0
// What every mvhsictl subcommand shares: the global options, the connection, and one way to call the daemon,
// print the answer and fail. A subcommand lives in cmd_<name>.cpp and defines
// `void register_<name>(CLI::App& app, Session& session)`; the list is generated from the file names.
#pragma once

#include <CLI/CLI.hpp>
#include <iostream>
#include <string>

#include "access.h"
#include "client.h"
#include "output.h"

namespace mvhsi::ctl {

struct Globals {
  std::string server = "127.0.0.1:50051";
  bool json = false;
  double timeout_s = 10;
  AccessOptions access;
};

class Session {
 public:
  Globals globals;

  // A usage error (exit 2) when the access options cannot be used.
  Client connect() const;
};

// Ends the running subcommand with exit code `code` (its output and error line are already written).
[[noreturn]] inline void exitWith(int code) { throw CLI::RuntimeError(code); }

inline Client Session::connect() const {
  Access access = loadAccess(globals.access);
  if (!access.error.empty()) {
    std::cerr << "mvhsictl: " << access.error << "\n";
    exitWith(kExitUsage);
  }
  return Client(globals.server, globals.timeout_s, std::move(access.credentials), std::move(access.token));
}

// One unary RPC under the --timeout deadline: `rpc(client, context, &response)`. An RPC error is reported on
// one line and ends the subcommand with exit 1.
template <typename Response, typename Rpc>
Response call(const Session& s, Rpc&& rpc) {
  Client client = s.connect();
  auto ctx = client.context();
  Response response;
  const grpc::Status st = rpc(client, ctx.get(), &response);
  if (!st.ok()) exitWith(reportError(st, s.globals.server));
  return response;
}

// The answer: one JSON line with --json, else `human(message)`.
template <typename Message, typename Human>
void print(const Session& s, const Message& message, Human&& human) {
  if (s.globals.json)
    std::cout << toJson(message) << "\n";
  else
    human(message);
}

}  // namespace mvhsi::ctl
