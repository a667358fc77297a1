// SPDX-License-Identifier: Apache-2.0
#include "tests/daemon/support/sim_daemon_core.h"

#include <fmt/format.h>

#include "drivers/rig/rig.h"

namespace mvhsi::daemon::testing {

std::string simRigYaml(const SimRigYaml& rig) {
  const bool processing = !rig.processing_mode.empty();
  return fmt::format(R"(
rig: {{name: {}}}
simulation: {{renderer: synthetic, seed: 7}}
devices:
  dslr: {{backend: sim, width: 429, height: 285}}
  ccd: {{backend: sim, width: {}, height: {}}}
  lctf: {{backend: sim}}
  lamp: {{backend: sim}}
  ol490: {{backend: sim}}
  trigger: {{backend: sim}}
sequencer: {{wavelengths_nm: [520, 560], exposure_s: 0.05}}
storage: {{reserve_mb: 1}}
processing: {{enabled: {}, command: ["{}", "{}", "{{capture_dir}}", "{{out_dir}}"], timeout_s: 20}}
)",
                     rig.name, rig.ccd_width, rig.ccd_height, processing ? "true" : "false",
                     rig.fake_processor.string(), processing ? rig.processing_mode : "ok");
}

StatusOr<SimDaemonCore> makeSimDaemonCore(const std::string& yaml, const std::string& name,
                                          const std::filesystem::path& data_root, Clock& clock) {
  auto root = drivers::parseYaml(yaml, name);
  if (!root.ok()) return root.status();
  SimDaemonCore core;
  MVHSI_ASSIGN_OR_RETURN(core.config, parseDaemonConfig(*root, name));
  drivers::RigOptions o;
  o.clock = &clock;
  o.force_zero_latency = true;
  for (const auto& s : daemonSections()) o.other_top_level_keys.insert(s);
  auto rig = drivers::buildRig(*root, name, ".", o);
  if (!rig.ok()) return rig.status();
  core.devices = std::make_unique<DeviceManager>(std::move(*rig), clock);
  MVHSI_RETURN_IF_ERROR(core.devices->openAll());
  core.store = std::make_unique<CaptureStore>(data_root);
  MVHSI_RETURN_IF_ERROR(core.store->init());
  MVHSI_ASSIGN_OR_RETURN(core.catalogue, Catalogue::open(core.store->cataloguePath()));
  return core;
}

}  // namespace mvhsi::daemon::testing
