// SPDX-License-Identifier: Apache-2.0
// UsbBus over libusb 1.0: one libusb context per LibusbBus (no default context, so nothing global), device
// lists and handles released by RAII. String descriptors need the device opened, which the udev rules
// (systemd/udev/70-mvhsi.rules) allow for the rig's devices; others list with empty strings.
#pragma once

#include <memory>

#include "drivers/transport/usb_device.h"

struct libusb_context;

namespace mvhsi::drivers {

class LibusbBus final : public UsbBus {
 public:
  // Unavailable when libusb cannot initialise (no usbfs, as in a container without /dev/bus/usb).
  static StatusOr<std::unique_ptr<LibusbBus>> create();
  ~LibusbBus() override;

  StatusOr<std::vector<UsbDeviceInfo>> list() override;

 private:
  explicit LibusbBus(libusb_context* context) : context_(context) {}
  libusb_context* context_;
};

}  // namespace mvhsi::drivers
