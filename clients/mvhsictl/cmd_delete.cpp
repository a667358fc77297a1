// SPDX-License-Identifier: Apache-2.0
#include "session.h"

namespace mvhsi::ctl {

// `mvhsictl delete ID [--force]`
void register_delete(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("delete", "Delete a capture and its files");
  auto req = std::make_shared<v1::DeleteCaptureRequest>();
  cmd->add_option_function<std::string>("id", [req](const std::string& v) { req->set_id(v); })->required();
  cmd->add_flag_function(
      "--force", [req](int64_t n) { req->set_force(n > 0); },
      "Even if other captures use its white/dark frames");
  cmd->callback([&s, req] {
    call<v1::DeleteCaptureResponse>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.captures->DeleteCapture(ctx, *req, r); });
    if (s.globals.json)
      std::cout << "{\"deleted\":\"" << req->id() << "\"}\n";
    else
      std::cout << "deleted " << req->id() << "\n";
  });
}

}  // namespace mvhsi::ctl
