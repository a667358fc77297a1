// SPDX-License-Identifier: Apache-2.0
#include "session.h"

namespace mvhsi::ctl {

// `mvhsictl devices [ROLE]`
void register_devices(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("devices", "List devices, or show one device's properties");
  auto role = std::make_shared<std::string>();
  cmd->add_option("role", *role, "dslr | ccd | lctf | ol490 | lamp | trigger");
  cmd->callback([&s, role] {
    if (role->empty()) {
      v1::ListDevicesRequest req;
      req.set_with_properties(s.globals.json);
      auto resp = call<v1::ListDevicesResponse>(
          s, [&](Client& c, auto* ctx, auto* r) { return c.devices->ListDevices(ctx, req, r); });
      return print(s, resp, printDevices);
    }
    v1::GetDeviceRequest req;
    req.set_role(*role);
    auto device =
        call<v1::Device>(s, [&](Client& c, auto* ctx, auto* r) { return c.devices->GetDevice(ctx, req, r); });
    print(s, device, printDevice);
  });
}

}  // namespace mvhsi::ctl
