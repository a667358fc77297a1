// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/usb_device_fake.h"

#include <algorithm>

namespace mvhsi::drivers {

void FakeUsbBus::plug(UsbDeviceInfo device) {
  std::lock_guard lock(mutex_);
  devices_.push_back(std::move(device));
}

void FakeUsbBus::unplug(uint16_t vendor_id, uint16_t product_id) {
  std::lock_guard lock(mutex_);
  std::erase_if(devices_, [&](const UsbDeviceInfo& d) {
    return d.vendor_id == vendor_id && d.product_id == product_id;
  });
}

void FakeUsbBus::setUnusable(bool unusable) {
  std::lock_guard lock(mutex_);
  unusable_ = unusable;
}

StatusOr<std::vector<UsbDeviceInfo>> FakeUsbBus::list() {
  std::lock_guard lock(mutex_);
  if (unusable_)
    return absl::UnavailableError(
        "USB cannot be used: libusb_init failed: Other error (is /dev/bus/usb present and readable?)");
  return devices_;
}

}  // namespace mvhsi::drivers
