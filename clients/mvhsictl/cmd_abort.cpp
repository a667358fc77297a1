// SPDX-License-Identifier: Apache-2.0
#include "session.h"

namespace mvhsi::ctl {

// `mvhsictl abort [ID] [--reason TEXT]`
void register_abort(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("abort", "Abort the running capture");
  auto req = std::make_shared<v1::AbortCaptureRequest>();
  cmd->add_option_function<std::string>(
      "id", [req](const std::string& v) { req->set_id(v); }, "Only if this capture is the one running");
  cmd->add_option_function<std::string>("--reason", [req](const std::string& v) { req->set_reason(v); });
  cmd->callback([&s, req] {
    auto resp = call<v1::AbortCaptureResponse>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.captures->AbortCapture(ctx, *req, r); });
    print(s, resp,
          [](const v1::AbortCaptureResponse& m) { std::cout << "aborting " << m.capture_id() << "\n"; });
  });
}

}  // namespace mvhsi::ctl
