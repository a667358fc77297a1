// SPDX-License-Identifier: Apache-2.0
#include "drivers/simulation/disturbances.h"

namespace mvhsi::drivers::simulation {

void registerDisturbanceProperties(PropertySet& properties, SimWorld& world) {
  properties.add(
      PropertyDescriptor{.name = "sim_ambient_dn_per_s",
                         .type = PropertyType::Double,
                         .unit = "DN/s",
                         .description = "simulator: stray room light on the sensor (dark frames see it too)",
                         .min = 0.0,
                         .max = 1e7,
                         .settable_while_busy = true},
      [&world] { return PropertyValue(world.ambientLight()); },
      [&world](const PropertyValue& v) {
        world.setAmbientLight(std::get<double>(v));
        return OkStatus();
      });
  properties.add(
      PropertyDescriptor{.name = "sim_subject_shift_px",
                         .type = PropertyType::Double,
                         .unit = "px",
                         .description = "simulator: the subject's image moved right by this (sensor pixels)",
                         .min = -10000.0,
                         .max = 10000.0,
                         .settable_while_busy = true},
      [&world] { return PropertyValue(world.subjectShift()); },
      [&world](const PropertyValue& v) {
        world.setSubjectShift(std::get<double>(v));
        return OkStatus();
      });
}

}  // namespace mvhsi::drivers::simulation
