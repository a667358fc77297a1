// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/usb_device_libusb.h"

#include <fmt/format.h>
#include <libusb-1.0/libusb.h>

namespace mvhsi::drivers {

namespace {

struct DeviceListDeleter {
  void operator()(libusb_device** list) const { libusb_free_device_list(list, 1); }
};
struct HandleDeleter {
  void operator()(libusb_device_handle* h) const { libusb_close(h); }
};
using DeviceList = std::unique_ptr<libusb_device*, DeviceListDeleter>;
using Handle = std::unique_ptr<libusb_device_handle, HandleDeleter>;

std::string stringDescriptor(libusb_device_handle* h, uint8_t index) {
  if (index == 0) return {};
  unsigned char buf[256];
  const int n = libusb_get_string_descriptor_ascii(h, index, buf, sizeof buf);
  return n > 0 ? std::string(reinterpret_cast<const char*>(buf), size_t(n)) : std::string();
}

UsbDeviceInfo describeDevice(libusb_device* dev, const libusb_device_descriptor& d) {
  UsbDeviceInfo info;
  info.vendor_id = d.idVendor;
  info.product_id = d.idProduct;
  info.device_class = d.bDeviceClass;
  info.bus = libusb_get_bus_number(dev);
  info.address = libusb_get_device_address(dev);
  uint8_t ports[8];
  const int n = libusb_get_port_numbers(dev, ports, sizeof ports);
  if (n > 0) {
    info.port_path = fmt::format("{}-{}", info.bus, ports[0]);
    for (int i = 1; i < n; ++i) info.port_path += fmt::format(".{}", ports[i]);
  }
  libusb_device_handle* raw = nullptr;
  if (libusb_open(dev, &raw) == LIBUSB_SUCCESS) {
    Handle h(raw);
    info.manufacturer = stringDescriptor(h.get(), d.iManufacturer);
    info.product = stringDescriptor(h.get(), d.iProduct);
    info.serial = stringDescriptor(h.get(), d.iSerialNumber);
  }
  return info;
}

}  // namespace

StatusOr<std::unique_ptr<LibusbBus>> LibusbBus::create() {
  libusb_context* context = nullptr;
  const int rc = libusb_init(&context);
  if (rc != LIBUSB_SUCCESS)
    return absl::UnavailableError(
        fmt::format("USB cannot be used: libusb_init failed: {} (is /dev/bus/usb present and readable?)",
                    libusb_strerror(rc)));
  return std::unique_ptr<LibusbBus>(new LibusbBus(context));
}

LibusbBus::~LibusbBus() { libusb_exit(context_); }

StatusOr<std::vector<UsbDeviceInfo>> LibusbBus::list() {
  libusb_device** raw = nullptr;
  const ssize_t n = libusb_get_device_list(context_, &raw);
  if (n < 0)
    return absl::UnavailableError(
        fmt::format("listing USB devices failed: {}", libusb_strerror(static_cast<int>(n))));
  DeviceList list(raw);
  std::vector<UsbDeviceInfo> out;
  for (ssize_t i = 0; i < n; ++i) {
    libusb_device_descriptor d{};
    if (libusb_get_device_descriptor(raw[i], &d) != LIBUSB_SUCCESS) continue;
    out.push_back(describeDevice(raw[i], d));
  }
  return out;
}

}  // namespace mvhsi::drivers
