// SPDX-License-Identifier: Apache-2.0
#include "follow_events.h"

namespace mvhsi::ctl {

// `mvhsictl wait ID [--processing]`
void register_wait(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("wait", "Follow a capture (and its processing) until it ends");
  auto req = std::make_shared<v1::WatchCaptureRequest>();
  cmd->add_option_function<std::string>("id", [req](const std::string& v) { req->set_id(v); })->required();
  cmd->add_flag_function(
      "--processing", [req](int64_t n) { req->set_include_processing(n > 0); },
      "Until its processing ends too");
  cmd->callback([&s, req] {
    Client c = s.connect();
    auto ctx = c.context(true);
    auto reader = c.captures->WatchCapture(ctx.get(), *req);
    if (int code = followEvents(s, c, *reader, false)) exitWith(code);
  });
}

}  // namespace mvhsi::ctl
