// SPDX-License-Identifier: Apache-2.0
// The USB and GPIO seams: finding a device by VID:PID and serial (fake and, as far as this machine allows,
// libusb), and the real libgpiod wrapper's "no chip".
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cerrno>
#include <filesystem>

#include "drivers/transport/usb_device_fake.h"
#if MVHSI_HAVE_LIBUSB
#include "drivers/transport/usb_device_libusb.h"
#endif
#if MVHSI_HAVE_GPIOD
#include "drivers/transport/gpio_chip_gpiod.h"
#endif

namespace mvhsi::drivers {
namespace {

using ::testing::HasSubstr;

UsbDeviceInfo ftdi(std::string serial) {
  return {.vendor_id = 0x0403,
          .product_id = 0x6001,
          .bus = 1,
          .address = 4,
          .port_path = "1-1.2",
          .manufacturer = "FTDI",
          .product = "FT232R USB UART",
          .serial = std::move(serial)};
}

TEST(UsbId, Parses) {
  auto m = parseUsbId("0403:6001");
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(*m->vendor_id, 0x0403);
  EXPECT_EQ(*m->product_id, 0x6001);
  auto any = parseUsbId("04a9:*");
  ASSERT_TRUE(any.ok());
  EXPECT_FALSE(any->product_id);
  for (const char* bad : {"0403", "0403:", "x403:6001", "12345:1", ""})
    EXPECT_EQ(parseUsbId(bad).status().code(), absl::StatusCode::kInvalidArgument) << bad;
}

TEST(FakeUsbBus, FindsOneDeviceByIdAndSerial) {
  FakeUsbBus bus;
  UsbMatch m = *parseUsbId("0403:6001");
  Status none = bus.find(m).status();
  EXPECT_EQ(none.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(none), HasSubstr("no USB device 0403:6001 (no USB device is present"));
  bus.plug(ftdi("A6008isP"));
  bus.plug(ftdi("FT9XYZ01"));
  Status two = bus.find(m).status();
  EXPECT_EQ(two.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(two), HasSubstr("name the one to use by its serial"));
  m.serial = "FT9XYZ01";
  auto one = bus.find(m);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->describe(), "0403:6001 FTDI FT232R USB UART (serial FT9XYZ01) on bus 1 port 1-1.2");
  bus.unplug(0x0403, 0x6001);
  EXPECT_EQ(bus.find(m).status().code(), absl::StatusCode::kNotFound);
  bus.setUnusable(true);
  EXPECT_EQ(bus.find(m).status().code(), absl::StatusCode::kUnavailable);
}

#if MVHSI_HAVE_LIBUSB
TEST(LibusbBus, ListsThisMachineAndSaysWhenADeviceIsAbsent) {
  auto bus = LibusbBus::create();
  if (!bus.ok()) {
    EXPECT_EQ(bus.status().code(), absl::StatusCode::kUnavailable);
    EXPECT_THAT(messageOf(bus.status()), HasSubstr("libusb_init failed"));
    return;
  }
  auto all = (*bus)->list();
  ASSERT_TRUE(all.ok()) << all.status();
  UsbMatch varispec = *parseUsbId("0403:6001");
  varispec.serial = "MVHSI-TEST-NO-SUCH-SERIAL";
  Status st = (*bus)->find(varispec).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st), HasSubstr("no USB device 0403:6001 with serial MVHSI-TEST-NO-SUCH-SERIAL"));
}
#endif

#if MVHSI_HAVE_GPIOD
TEST(GpiodChips, NoChipIsAClearError) {
  GpiodChips chips;
  const std::string name = "gpiochip-mvhsi-absent";
  Status st = chips.open(name).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st), HasSubstr("no GPIO chip 'gpiochip-mvhsi-absent'"));
  if (chips.list().empty()) {
    EXPECT_THAT(messageOf(st), HasSubstr("this machine has no GPIO chip"));
  }
}

TEST(GpiodChips, ErrnoBecomesAStatusCode) {
  EXPECT_EQ(gpioStatusFromErrno(EBUSY, "x").code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(gpioStatusFromErrno(ENODEV, "x").code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(gpioStatusFromErrno(EACCES, "x").code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(gpioStatusFromErrno(EACCES, "gpiochip0")), HasSubstr("'gpio' group"));
  EXPECT_EQ(gpioStatusFromErrno(EINVAL, "x").code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(gpioStatusFromErrno(ENOENT, "x").code(), absl::StatusCode::kNotFound);
}
#endif

}  // namespace
}  // namespace mvhsi::drivers
