// SPDX-License-Identifier: Apache-2.0
// GpioChips over libgpiod 1.6's C++ bindings (libgpiodcxx, the kernel's v1 GPIO character-device uAPI).
// libgpiod reports failures as std::system_error (and std::out_of_range, std::logic_error for misuse);
// every call here catches them and returns a Status (gpioStatusFromErrno names the code per errno).
#pragma once

#include "drivers/transport/gpio_chip.h"

namespace mvhsi::drivers {

class GpiodChips final : public GpioChips {
 public:
  StatusOr<std::unique_ptr<GpioChip>> open(std::string_view chip) override;
  std::vector<std::string> list() override;
};

// The Status for an errno from a GPIO call: ENOENT → NotFound, ENODEV/EIO → Unavailable (the chip has gone),
// EBUSY → Unavailable (held by another consumer), EACCES/EPERM → FailedPrecondition (permissions: the group
// and udev rule), EINVAL/EOPNOTSUPP → InvalidArgument (a flag the kernel or chip does not support),
// ETIMEDOUT → DeadlineExceeded; `what` is the message before the system's text.
Status gpioStatusFromErrno(int error, std::string_view what);

}  // namespace mvhsi::drivers
