// SPDX-License-Identifier: Apache-2.0
#include "session.h"

namespace mvhsi::ctl {

// `mvhsictl ack [CAPTURE_ID] [--prompt N]`: the operator did what the capture asked (placed the white tile,
// capped the lens).
void register_ack(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("ack", "Tell the running capture the operator did what it asked");
  auto req = std::make_shared<v1::AcknowledgePromptRequest>();
  cmd->add_option_function<std::string>(
      "id", [req](const std::string& v) { req->set_capture_id(v); },
      "The capture (default: the running one)");
  cmd->add_option_function<uint64_t>(
      "--prompt", [req](uint64_t v) { req->set_prompt_id(v); }, "The prompt (default: the one it waits for)");
  cmd->callback([&s, req] {
    auto resp = call<v1::AcknowledgePromptResponse>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.captures->AcknowledgePrompt(ctx, *req, r); });
    print(s, resp, [](const v1::AcknowledgePromptResponse& m) {
      std::cout << "acknowledged: " << m.text() << " (capture " << m.capture_id() << ")\n";
    });
  });
}

}  // namespace mvhsi::ctl
