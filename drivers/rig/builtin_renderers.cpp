// SPDX-License-Identifier: Apache-2.0
// Which renderers this build has. MVHSI_HAVE_RIG_RENDERER is defined (drivers/rig/CMakeLists.txt) when the
// target mvhsi_sim_rig_renderer exists; it defines registerRigRenderer().
#include "drivers/rig/rig.h"

namespace mvhsi::drivers {

simulation::RendererRegistry builtinRenderers() {
  simulation::RendererRegistry registry;
  simulation::registerSyntheticRenderer(registry);
#if MVHSI_HAVE_RIG_RENDERER
  simulation::registerRigRenderer(registry);
#endif
  return registry;
}

std::string defaultRendererName() { return builtinRenderers().has("rig") ? "rig" : "synthetic"; }

}  // namespace mvhsi::drivers
