// SPDX-License-Identifier: Apache-2.0
#include "session.h"

namespace mvhsi::ctl {

// `mvhsictl show ID`
void register_show(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("show", "Show a capture: metadata, files, checksums");
  auto req = std::make_shared<v1::GetCaptureRequest>();
  cmd->add_option_function<std::string>("id", [req](const std::string& v) { req->set_id(v); })->required();
  cmd->callback([&s, req] {
    auto capture = call<v1::Capture>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.captures->GetCapture(ctx, *req, r); });
    print(s, capture, printCapture);
  });
}

}  // namespace mvhsi::ctl
