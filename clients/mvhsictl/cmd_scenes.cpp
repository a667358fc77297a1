// SPDX-License-Identifier: Apache-2.0
#include "session.h"

namespace mvhsi::ctl {

// `mvhsictl scenes`: the simulated rig's scenes, the current one starred.
void register_scenes(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("scenes", "List the simulated rig's scenes");
  cmd->callback([&s] {
    auto resp = call<v1::ListScenesResponse>(s, [](Client& c, auto* ctx, auto* r) {
      return c.scenes->ListScenes(ctx, v1::ListScenesRequest{}, r);
    });
    print(s, resp, [](const v1::ListScenesResponse& m) {
      std::cout << "renderer " << m.renderer() << "\n";
      for (const auto& scene : m.scenes()) std::cout << (scene == m.current() ? "* " : "  ") << scene << "\n";
    });
  });
}

}  // namespace mvhsi::ctl
