// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/usb_device.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>

namespace mvhsi::drivers {

std::string UsbDeviceInfo::describe() const {
  std::string out = fmt::format("{:04x}:{:04x}", vendor_id, product_id);
  for (const std::string* s : {&manufacturer, &product})
    if (!s->empty()) out += " " + *s;
  if (!serial.empty()) out += fmt::format(" (serial {})", serial);
  out += fmt::format(" on bus {}", bus);
  if (!port_path.empty()) out += " port " + port_path;
  return out;
}

bool UsbMatch::matches(const UsbDeviceInfo& d) const {
  return (!vendor_id || *vendor_id == d.vendor_id) && (!product_id || *product_id == d.product_id) &&
         (serial.empty() || serial == d.serial);
}

std::string UsbMatch::describe() const {
  std::string out = vendor_id ? fmt::format("{:04x}", *vendor_id) : "*";
  out += product_id ? fmt::format(":{:04x}", *product_id) : ":*";
  if (!serial.empty()) out += " with serial " + serial;
  return out;
}

namespace {
std::optional<uint16_t> parseHex16(std::string_view s) {
  unsigned value = 0;
  if (s.empty() || s.size() > 4) return std::nullopt;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value, 16);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return uint16_t(value);
}
}  // namespace

StatusOr<UsbMatch> parseUsbId(std::string_view text) {
  const size_t colon = text.find(':');
  const auto bad = [&] {
    return absl::InvalidArgumentError(
        fmt::format("'{}' is not a USB id: write VID:PID in hexadecimal as lsusb prints it (0403:6001, or "
                    "0403:* for any product)",
                    text));
  };
  if (colon == std::string_view::npos) return bad();
  UsbMatch m;
  m.vendor_id = parseHex16(text.substr(0, colon));
  if (!m.vendor_id) return bad();
  const std::string_view pid = text.substr(colon + 1);
  if (pid != "*") {
    m.product_id = parseHex16(pid);
    if (!m.product_id) return bad();
  }
  return m;
}

namespace {
std::string listing(const std::vector<UsbDeviceInfo>& devices) {
  if (devices.empty()) return "no USB device is present";
  std::string out = "present: ";
  for (size_t i = 0; i < devices.size(); ++i) out += (i ? "; " : "") + devices[i].describe();
  return out;
}
}  // namespace

StatusOr<UsbDeviceInfo> UsbBus::find(const UsbMatch& match) {
  MVHSI_ASSIGN_OR_RETURN(std::vector<UsbDeviceInfo> all, list());
  std::vector<UsbDeviceInfo> hits;
  std::copy_if(all.begin(), all.end(), std::back_inserter(hits),
               [&](const auto& d) { return match.matches(d); });
  if (hits.empty())
    return absl::NotFoundError(fmt::format("no USB device {} ({}; check the cable, the power and lsusb)",
                                           match.describe(), listing(all)));
  if (hits.size() > 1)
    return absl::FailedPreconditionError(
        fmt::format("{} USB devices match {} ({}): name the one to use by its serial", hits.size(),
                    match.describe(), listing(hits)));
  return hits.front();
}

StatusOr<std::vector<UsbDeviceInfo>> UsbBus::byVendor(const std::vector<uint16_t>& vendors) {
  MVHSI_ASSIGN_OR_RETURN(std::vector<UsbDeviceInfo> all, list());
  std::vector<UsbDeviceInfo> out;
  for (const auto& d : all)
    if (std::find(vendors.begin(), vendors.end(), d.vendor_id) != vendors.end()) out.push_back(d);
  return out;
}

}  // namespace mvhsi::drivers
