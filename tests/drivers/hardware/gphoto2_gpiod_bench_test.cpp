// SPDX-License-Identifier: Apache-2.0
// Bench tests for the gphoto2 and gpiod backends on real devices (label `hardware`). Each skips unless its
// device is there and named in the environment:
//   MVHSI_HW_CAMERA="Canon EOS 600D" MVHSI_HW_PORT="usb:001,005"   (both empty: the camera autodetect finds)
//   MVHSI_HW_CAMERA_ENABLE=1                                        (the camera test fires the shutter)
//   MVHSI_HW_GPIO_CHIP=gpiochip0 MVHSI_HW_GPIO_OUT=17 MVHSI_HW_GPIO_IN=27  (a wire from OUT to IN)
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "core/base/clock.h"
#include "drivers/still_camera/gphoto2_still_camera.h"
#include "drivers/transport/gphoto2_camera_lib.h"
#include "drivers/transport/gpio_chip_gpiod.h"
#include "drivers/trigger/gpiod_trigger.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

TEST(Gphoto2Bench, CapturesAndDownloadsAJpeg) {
  if (env("MVHSI_HW_CAMERA_ENABLE") != "1") GTEST_SKIP() << "set MVHSI_HW_CAMERA_ENABLE=1 to fire a camera";
  auto library = std::make_shared<LibGphoto2>();
  Gphoto2StillCameraConfig c;
  c.connection = {env("MVHSI_HW_CAMERA"), env("MVHSI_HW_PORT")};
  c.iso_widget = c.shutter_widget = c.aperture_widget = c.format_widget = "";  // as the camera is set
  SteadyClock clock;
  Gphoto2StillCamera cam(c, library, nullptr, clock);
  Status st = cam.open();
  if (st.code() == absl::StatusCode::kUnavailable) GTEST_SKIP() << messageOf(st);
  ASSERT_TRUE(st.ok()) << st;
  auto img = cam.capture();
  ASSERT_TRUE(img.ok()) << img.status();
  EXPECT_FALSE(img->rgb.empty());
  ASSERT_FALSE(img->camera_files.empty());
  EXPECT_GT(img->camera_files[0].bytes.size(), 1000u);
}

TEST(GpiodBench, APulseOnOneLineIsAnEdgePairOnTheOther) {
  const std::string chip = env("MVHSI_HW_GPIO_CHIP");
  if (chip.empty())
    GTEST_SKIP() << "set MVHSI_HW_GPIO_CHIP, MVHSI_HW_GPIO_OUT and MVHSI_HW_GPIO_IN (wired together)";
  GpiodTriggerConfig c;
  c.chip = chip;
  c.lines = {{.line = {"out", LineDirection::Output, false},
              .offset = unsigned(std::stoul(env("MVHSI_HW_GPIO_OUT")))},
             {.line = {"in", LineDirection::Input, false},
              .offset = unsigned(std::stoul(env("MVHSI_HW_GPIO_IN"))),
              .edges = GpioEdges::Both}};
  SteadyClock clock;
  GpiodTrigger t(c, std::make_shared<GpiodChips>(), clock);
  ASSERT_TRUE(t.open().ok()) << t.open();
  ASSERT_TRUE(t.pulse("out", 10ms).ok());
  auto rise = t.waitEdge("in", 1s);
  auto fall = t.waitEdge("in", 1s);
  ASSERT_TRUE(rise.ok() && *rise) << rise.status();
  ASSERT_TRUE(fall.ok() && *fall) << fall.status();
  EXPECT_EQ((*rise)->edge, Edge::Rising);
  EXPECT_EQ((*fall)->edge, Edge::Falling);
  const auto width = (*fall)->timestamp - (*rise)->timestamp;
  RecordProperty("pulse_width_ns", std::to_string(width.count()));
  EXPECT_GE(width, 10ms);
}

}  // namespace
}  // namespace mvhsi::drivers
