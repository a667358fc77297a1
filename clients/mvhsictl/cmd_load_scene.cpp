// SPDX-License-Identifier: Apache-2.0
#include "session.h"

namespace mvhsi::ctl {

// `mvhsictl load-scene NAME [--param key=value …]`
void register_load_scene(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("load-scene", "Load a scene on the simulated rig");
  auto req = std::make_shared<v1::LoadSceneRequest>();
  auto params = std::make_shared<std::vector<std::string>>();
  cmd->add_option_function<std::string>("scene", [req](const std::string& v) { req->set_scene(v); })
      ->required();
  cmd->add_option("--param", *params, "key=value (repeatable)");
  cmd->callback([&s, req, params] {
    for (const auto& p : *params) {
      const auto eq = p.find('=');
      if (eq == std::string::npos) throw CLI::ValidationError("--param", "'" + p + "' is not key=value");
      (*req->mutable_params())[p.substr(0, eq)] = p.substr(eq + 1);
    }
    auto resp = call<v1::LoadSceneResponse>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.scenes->LoadScene(ctx, *req, r); });
    print(s, resp, [](const v1::LoadSceneResponse& m) { std::cout << "loaded " << m.scene() << "\n"; });
  });
}

}  // namespace mvhsi::ctl
