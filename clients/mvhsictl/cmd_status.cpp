// SPDX-License-Identifier: Apache-2.0
#include "session.h"

namespace mvhsi::ctl {

namespace {

void watchStatus(const Session& s) {
  Client c = s.connect();
  auto ctx = c.context(true);
  auto reader = c.daemon->WatchStatus(ctx.get(), v1::WatchStatusRequest{});
  v1::DaemonStatus status;
  while (reader->Read(&status)) {
    print(s, status, [](const v1::DaemonStatus& m) {
      printStatus(m);
      std::cout << "\n";
    });
    std::cout << std::flush;
  }
  const grpc::Status st = reader->Finish();
  if (!st.ok()) exitWith(reportError(st, s.globals.server));
}

}  // namespace

// `mvhsictl status [--watch]`
void register_status(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("status", "Daemon status");
  auto watch = std::make_shared<bool>(false);
  cmd->add_flag("--watch", *watch, "Keep printing status changes");
  cmd->callback([&s, watch] {
    if (*watch) return watchStatus(s);
    auto status = call<v1::DaemonStatus>(
        s, [](Client& c, auto* ctx, auto* r) { return c.daemon->GetStatus(ctx, v1::GetStatusRequest{}, r); });
    print(s, status, printStatus);
  });
}

}  // namespace mvhsi::ctl
