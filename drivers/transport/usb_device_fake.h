// SPDX-License-Identifier: Apache-2.0
// A UsbBus whose devices a test plugs and unplugs; `unusable` makes list() fail as libusb does without usbfs.
#pragma once

#include <mutex>

#include "drivers/transport/usb_device.h"

namespace mvhsi::drivers {

class FakeUsbBus final : public UsbBus {
 public:
  void plug(UsbDeviceInfo device);
  void unplug(uint16_t vendor_id, uint16_t product_id);
  void setUnusable(bool unusable);

  StatusOr<std::vector<UsbDeviceInfo>> list() override;

 private:
  std::mutex mutex_;
  std::vector<UsbDeviceInfo> devices_;
  bool unusable_ = false;
};

}  // namespace mvhsi::drivers
