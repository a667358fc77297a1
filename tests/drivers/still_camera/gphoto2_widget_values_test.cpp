// SPDX-License-Identifier: Apache-2.0
// Exposure values in the forms ptp2 and the pentax camlib put in their widgets, and snapping to a widget.
#include "drivers/still_camera/gphoto2_widget_values.h"

#include <gtest/gtest.h>

#include "drivers/transport/gphoto2_camera_fake.h"

namespace mvhsi::drivers {
namespace {

TEST(Gphoto2WidgetValues, ParsesTheCamerasForms) {
  EXPECT_DOUBLE_EQ(*parseShutterS("1/125"), 1.0 / 125);
  EXPECT_DOUBLE_EQ(*parseShutterS("0.3"), 0.3);
  EXPECT_DOUBLE_EQ(*parseShutterS("30\""), 30.0);
  EXPECT_DOUBLE_EQ(*parseShutterS("13/10"), 1.3);
  EXPECT_DOUBLE_EQ(*parseShutterS("2.5s"), 2.5);
  EXPECT_FALSE(parseShutterS("bulb"));
  EXPECT_FALSE(parseShutterS("1/0"));
  EXPECT_DOUBLE_EQ(*parseAperture("f/5.6"), 5.6);
  EXPECT_DOUBLE_EQ(*parseAperture("F11"), 11.0);
  EXPECT_DOUBLE_EQ(*parseAperture("8"), 8.0);
  EXPECT_FALSE(parseAperture("implicit auto"));
  EXPECT_DOUBLE_EQ(*parseIso("ISO 400"), 400);
  EXPECT_DOUBLE_EQ(*parseIso("3200"), 3200);
  EXPECT_FALSE(parseIso("Auto"));
}

TEST(Gphoto2WidgetValues, TextWidgetsGetTheValueWrittenOut) {
  // The pentax camlib reads its shutter text with "%d/%d".
  EXPECT_EQ(formatSetting(ExposureSetting::Shutter, 1.0 / 60), "1/60");
  EXPECT_EQ(formatSetting(ExposureSetting::Shutter, 2.0), "2/1");
  EXPECT_EQ(formatSetting(ExposureSetting::Shutter, 1.3), "13/10");
  EXPECT_EQ(formatSetting(ExposureSetting::Aperture, 5.6), "5.6");
  EXPECT_EQ(formatSetting(ExposureSetting::Aperture, 8.0), "8");
  EXPECT_EQ(*widgetValueFor(fakeText("shutterspeed", "1/125"), ExposureSetting::Shutter, 0.25), "1/4");
}

TEST(Gphoto2WidgetValues, RadioWidgetsSnapToTheNearestChoice) {
  const GpWidget iso = fakeRadio("iso", {"Auto", "100", "200", "400", "800", "1600", "3200", "6400"}, "Auto");
  EXPECT_EQ(*widgetValueFor(iso, ExposureSetting::Iso, 450), "400");
  EXPECT_EQ(*widgetValueFor(iso, ExposureSetting::Iso, 280), "200");  // just under half a stop above 200
  EXPECT_EQ(*widgetValueFor(iso, ExposureSetting::Iso, 6400), "6400");
  EXPECT_EQ(widgetValueFor(iso, ExposureSetting::Iso, 25600).status().code(), absl::StatusCode::kOutOfRange);
  const GpWidget shutter =
      fakeRadio("shutterspeed", {"bulb", "30", "1", "0.5", "1/60", "1/125", "1/250"}, "1/60");
  EXPECT_EQ(*widgetValueFor(shutter, ExposureSetting::Shutter, 1.0 / 100), "1/125");
  EXPECT_EQ(*widgetValueFor(shutter, ExposureSetting::Shutter, 0.6), "0.5");
  EXPECT_EQ(widgetValueFor(shutter, ExposureSetting::Shutter, 1.0 / 4000).status().code(),
            absl::StatusCode::kOutOfRange);
  const GpWidget aperture = fakeRadio("f-number", {"f/3.5", "f/4", "f/5.6", "f/8", "f/11", "f/22"}, "f/8");
  EXPECT_EQ(*widgetValueFor(aperture, ExposureSetting::Aperture, 6.3), "f/5.6");
  EXPECT_EQ(*widgetValueFor(aperture, ExposureSetting::Aperture, 3.3), "f/3.5");  // within a third of a stop
  EXPECT_EQ(widgetValueFor(aperture, ExposureSetting::Aperture, 1.4).status().code(),
            absl::StatusCode::kOutOfRange);
}

TEST(Gphoto2WidgetValues, UnusableWidgetsAreRefused) {
  GpWidget ro = fakeRadio("iso", {"100", "200"}, "100");
  ro.read_only = true;
  EXPECT_EQ(widgetValueFor(ro, ExposureSetting::Iso, 100).status().code(),
            absl::StatusCode::kFailedPrecondition);
  const GpWidget odd = fakeRadio("iso", {"Low", "High"}, "Low");
  EXPECT_EQ(widgetValueFor(odd, ExposureSetting::Iso, 100).status().code(),
            absl::StatusCode::kFailedPrecondition);
  GpWidget range{
      .name = "exposurecompensation", .type = GpWidgetType::Range, .min = 100, .max = 1600, .step = 100};
  EXPECT_EQ(*widgetValueFor(range, ExposureSetting::Iso, 420), "400");
}

}  // namespace
}  // namespace mvhsi::drivers
