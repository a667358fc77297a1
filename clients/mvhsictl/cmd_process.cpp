// SPDX-License-Identifier: Apache-2.0
#include "follow_events.h"

namespace mvhsi::ctl {

// `mvhsictl process ID`
void register_process(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("process", "(Re)run post-capture processing of a capture");
  auto req = std::make_shared<v1::ProcessCaptureRequest>();
  cmd->add_option_function<std::string>("id", [req](const std::string& v) { req->set_id(v); })->required();
  cmd->callback([&s, req] {
    Client c = s.connect();
    auto ctx = c.context(true);
    auto reader = c.captures->ProcessCapture(ctx.get(), *req);
    if (int code = followEvents(s, c, *reader, false)) exitWith(code);
  });
}

}  // namespace mvhsi::ctl
