// SPDX-License-Identifier: Apache-2.0
// mvhsid's configuration file (daemon/config/*.yaml): YAML syntax, the daemon's own sections
// (parseDaemonConfig) and the rig/device sections (buildRig) on the simulated backends with the synthetic
// renderer. Hardware backends are left out on purpose: building one may touch a device node or a port.
#include <string>

#include "core/base/clock.h"
#include "daemon/config/daemon_config.h"
#include "drivers/rig/rig.h"
#include "drivers/simulation/renderer_registry.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

void buildSimRig(const YAML::Node& root, const std::string& text) {
  using namespace mvhsi;
  drivers::BackendRegistry backends;
  drivers::registerSimBackends(backends);
  drivers::simulation::RendererRegistry renderers;
  drivers::simulation::registerSyntheticRenderer(renderers);
  VirtualClock clock;
  drivers::RigOptions options;
  options.clock = &clock;
  options.force_zero_latency = true;
  options.renderer_override = "synthetic";
  options.backends = &backends;
  options.renderers = &renderers;
  options.config_text = text;
  for (const auto& s : daemon::daemonSections()) options.other_top_level_keys.insert(s);
  (void)drivers::buildRig(root, "fuzz.yaml", fuzz::scratchDir(), options);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(mvhsi::fuzz::asText(data, size));
  auto root = mvhsi::drivers::parseYaml(text, "fuzz.yaml");
  if (!root.ok()) return 0;
  (void)mvhsi::daemon::parseDaemonConfig(*root, "fuzz.yaml");
  buildSimRig(*root, text);
  return 0;
}
