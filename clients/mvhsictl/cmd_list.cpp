// SPDX-License-Identifier: Apache-2.0
#include "session.h"

namespace mvhsi::ctl {

// `mvhsictl list [--subject ID] [--session ID] [--run ID] [--state S] [--kind K] [--limit N]`, newest first.
void register_list(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("list", "List captures, newest first");
  auto req = std::make_shared<v1::ListCapturesRequest>();
  cmd->add_option_function<std::string>("--subject", [req](const std::string& v) { req->set_subject_id(v); });
  cmd->add_option_function<std::string>("--session", [req](const std::string& v) { req->set_session_id(v); });
  cmd->add_option_function<std::string>(
      "--run", [req](const std::string& v) { req->set_run_id(v); }, "The captures of one protocol run");
  cmd->add_option_function<std::string>("--state", [req](const std::string& v) { req->set_state(v); });
  cmd->add_option_function<std::string>("--kind", [req](const std::string& v) { req->set_kind(v); });
  cmd->add_option_function<int>("--limit", [req](int v) { req->set_limit(v); });
  cmd->callback([&s, req] {
    auto resp = call<v1::ListCapturesResponse>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.captures->ListCaptures(ctx, *req, r); });
    print(s, resp, printCaptures);
  });
}

}  // namespace mvhsi::ctl
