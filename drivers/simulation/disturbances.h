// SPDX-License-Identifier: Apache-2.0
// The SimWorld's disturbances (stray ambient light, subject motion) as properties of the simulated CCD, so a
// client or a test sets them like any fault-injection knob, also during a capture or a protocol run:
//   mvhsictl set ccd sim_ambient_dn_per_s 2000     room light on
//   mvhsictl set ccd sim_subject_shift_px 12       the subject moved
#pragma once

#include "drivers/common/property.h"
#include "drivers/simulation/scene_renderer.h"

namespace mvhsi::drivers::simulation {

void registerDisturbanceProperties(PropertySet& properties, SimWorld& world);

}  // namespace mvhsi::drivers::simulation
