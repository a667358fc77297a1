// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/gpio_chip.h"

namespace mvhsi::drivers {

std::string describeChips(const std::vector<std::string>& chips) {
  if (chips.empty()) return "this machine has no GPIO chip";
  std::string out = "present: ";
  for (size_t i = 0; i < chips.size(); ++i) out += (i ? ", " : "") + chips[i];
  return out;
}

}  // namespace mvhsi::drivers
