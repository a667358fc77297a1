// SPDX-License-Identifier: Apache-2.0
#include <fmt/format.h>

#include "session.h"

namespace mvhsi::ctl {

// `mvhsictl set ROLE NAME VALUE`: the daemon parses VALUE by the property's type.
void register_set(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("set", "Set a device property (value parsed by the property's type)");
  auto req = std::make_shared<v1::SetPropertyRequest>();
  cmd->add_option_function<std::string>("role", [req](const std::string& v) { req->set_role(v); })
      ->required();
  cmd->add_option_function<std::string>("name", [req](const std::string& v) { req->set_name(v); })
      ->required();
  cmd->add_option_function<std::string>("value", [req](const std::string& v) { req->set_text(v); })
      ->required();
  cmd->callback([&s, req] {
    auto resp = call<v1::SetPropertyResponse>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.devices->SetProperty(ctx, *req, r); });
    print(s, resp, [&](const v1::SetPropertyResponse& m) {
      std::cout << fmt::format("{}.{} = {} {}\n", req->role(), req->name(), valueText(m.property().value()),
                               m.property().unit());
    });
  });
}

}  // namespace mvhsi::ctl
