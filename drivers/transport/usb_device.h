// SPDX-License-Identifier: Apache-2.0
// The USB transport seam: which devices are on the bus, found by VID:PID and serial, so a backend can say
// what is (or is not) plugged in ("no FTDI 0403:6001 with serial X; present: …"). LibusbBus
// (usb_device_libusb.h) is the real one over libusb 1.0, FakeUsbBus (usb_device_fake.h) the fake.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::drivers {

struct UsbDeviceInfo {
  uint16_t vendor_id = 0;
  uint16_t product_id = 0;
  uint8_t bus = 0;
  uint8_t address = 0;
  std::string port_path{};  // "1-1.4", as sysfs names it
  uint8_t device_class = 0;
  // String descriptors; empty when the device has none or may not be opened (permissions: the udev rules).
  std::string manufacturer{};
  std::string product{};
  std::string serial{};

  // "0403:6001 FTDI FT232R USB UART (serial A6008isP) on bus 1 port 1-1.4"
  std::string describe() const;
};

struct UsbMatch {
  std::optional<uint16_t> vendor_id{};
  std::optional<uint16_t> product_id{};
  std::string serial{};  // empty = any

  bool matches(const UsbDeviceInfo& device) const;
  std::string describe() const;  // "0403:6001 with serial A6008isP"
};

// Parses "0403:6001" or "0403:*" (hexadecimal, as lsusb prints it); InvalidArgument otherwise.
StatusOr<UsbMatch> parseUsbId(std::string_view text);

class UsbBus {
 public:
  virtual ~UsbBus() = default;
  // Every device on every bus. Unavailable when USB cannot be used at all (no usbfs: the message says so).
  virtual StatusOr<std::vector<UsbDeviceInfo>> list() = 0;

  // The one device matching `match`: NotFound naming what is present, FailedPrecondition when several match
  // (add the serial).
  StatusOr<UsbDeviceInfo> find(const UsbMatch& match);
  // Every device whose vendor is in `vendors` (e.g. the camera makers), for messages.
  StatusOr<std::vector<UsbDeviceInfo>> byVendor(const std::vector<uint16_t>& vendors);
};

}  // namespace mvhsi::drivers
