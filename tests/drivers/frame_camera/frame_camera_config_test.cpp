// SPDX-License-Identifier: Apache-2.0
// The rig-config side of the hardware frame cameras: the example configs load with every key they
// document, and bad values name the file, the key and what to do.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "drivers/frame_camera/v4l2_frame_camera.h"
#include "drivers/rig/rig.h"
#if MVHSI_HAVE_ARAVIS
#include "drivers/frame_camera/aravis_frame_camera.h"
#endif

namespace mvhsi::drivers {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::filesystem::path sourceDir() {
  const char* d = std::getenv("MVHSI_SOURCE_DIR");
  return d ? d : MVHSI_TEST_SOURCE_DIR;
}

class FrameCameraConfigTest : public ::testing::Test {
 protected:
  // The example files name a scene of the physically based renderer; the snippets need none.
  RigOptions options(bool synthetic = false) {
    RigOptions o;
    o.clock = &clock;
    if (synthetic) o.renderer_override = "synthetic";
    o.other_top_level_keys = {"sequencer", "storage", "processing", "preview", "server"};
    return o;
  }
  StatusOr<std::unique_ptr<Rig>> build(const std::string& ccd) {
    auto root = parseYaml("devices:\n  ccd:\n" + ccd, "rig.yaml");
    if (!root.ok()) return root.status();
    return buildRig(*root, "rig.yaml", ".", options(true));
  }
  std::string error(const std::string& ccd) {
    auto rig = build(ccd);
    EXPECT_FALSE(rig.ok()) << ccd;
    return rig.ok() ? "" : messageOf(rig.status());
  }
  VirtualClock clock;
};

TEST_F(FrameCameraConfigTest, V4l2ExampleLoadsWithItsSettings) {
  auto rig = loadRig(sourceDir() / "daemon/config/v4l2-ccd.yaml", options());
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto* cam = dynamic_cast<V4l2FrameCamera*>((*rig)->ccd());
  ASSERT_NE(cam, nullptr);
  EXPECT_EQ(cam->info().backend, "v4l2");
  EXPECT_EQ(cam->info().serial, "/dev/video0");
  EXPECT_DOUBLE_EQ(cam->settings().exposure_s, 0.2);
  EXPECT_EQ(cam->settings().trigger, TriggerMode::FreeRun);
  EXPECT_EQ(cam->state(), DeviceState::Closed);  // building a rig opens nothing
}

TEST_F(FrameCameraConfigTest, V4l2BadValuesNameTheKey) {
  EXPECT_THAT(error("    backend: v4l2\n"), AllOf(HasSubstr("rig.yaml"), HasSubstr("devices.ccd.camera"),
                                                  HasSubstr("is required"), HasSubstr("/dev/video0")));
  EXPECT_THAT(error("    backend: v4l2\n    camera: /dev/video0\n    trigger: software\n"),
              AllOf(HasSubstr("devices.ccd.trigger"), HasSubstr("free_run")));
  EXPECT_THAT(error("    backend: v4l2\n    camera: /dev/video0\n    pixel_format: Y10\n"),
              AllOf(HasSubstr("devices.ccd.pixel_format"), HasSubstr("Y16")));
  EXPECT_THAT(error("    backend: v4l2\n    camera: /dev/video0\n    exposure: 1\n"),
              AllOf(HasSubstr("devices.ccd.exposure"), HasSubstr("exposure_s")));
  EXPECT_THAT(error("    backend: v4l2\n    camera: /dev/video0\n    roi_width: 100\n"),
              HasSubstr("devices.ccd.roi_height"));
}

TEST_F(FrameCameraConfigTest, V4l2MissingNodeAtOpenNamesTheFileAndKey) {
  auto rig = build("    backend: v4l2\n    camera: /dev/video-mvhsi-test-absent\n");
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto st = (*rig)->ccd()->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st), AllOf(HasSubstr("ccd (v4l2)"), HasSubstr("rig.yaml:4: devices.ccd.camera"),
                                   HasSubstr("v4l2-ctl --list-devices")));
}

#if MVHSI_HAVE_ARAVIS
TEST_F(FrameCameraConfigTest, AravisExampleLoadsWithItsSettings) {
  auto rig = loadRig(sourceDir() / "daemon/config/aravis-ccd.yaml", options());
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto* cam = dynamic_cast<AravisFrameCamera*>((*rig)->ccd());
  ASSERT_NE(cam, nullptr);
  EXPECT_EQ(cam->info().backend, "aravis");
  EXPECT_EQ(cam->info().serial, "Aravis-GV01");
  EXPECT_EQ(cam->settings().roi, cv::Rect(0, 0, 1344, 1024));
  EXPECT_EQ(cam->settings().trigger, TriggerMode::Software);
  EXPECT_EQ(cam->settings().bit_depth, 16);
  EXPECT_EQ(cam->settings().trigger_line, "Line0");
  EXPECT_EQ(cam->settings().trigger_activation, TriggerActivation::RisingEdge);
  EXPECT_DOUBLE_EQ(cam->settings().trigger_delay_s, 0.0);
}

TEST_F(FrameCameraConfigTest, AravisBadValuesNameTheKey) {
  EXPECT_THAT(error("    backend: aravis\n    camera: X\n    trigger_activation: Rising\n"),
              AllOf(HasSubstr("devices.ccd.trigger_activation"), HasSubstr("FallingEdge")));
  EXPECT_THAT(error("    backend: aravis\n    camera: X\n    trigger_delay_s: -1\n"),
              HasSubstr("devices.ccd.trigger_delay_s"));
  EXPECT_THAT(error("    backend: aravis\n"),
              AllOf(HasSubstr("devices.ccd.camera"), HasSubstr("is required"), HasSubstr("arv-tool-0.8")));
  EXPECT_THAT(error("    backend: aravis\n    camera: X\n    packet_socket: maybe\n"),
              AllOf(HasSubstr("devices.ccd.packet_socket"), HasSubstr("auto")));
  EXPECT_THAT(error("    backend: aravis\n    camera: X\n    bit_depth: 10\n"),
              AllOf(HasSubstr("devices.ccd.bit_depth"), HasSubstr("8, 12 or 16")));
  EXPECT_THAT(error("    backend: aravis\n    camera: X\n    features: [GevSCPD]\n"),
              HasSubstr("devices.ccd.features"));
}

TEST_F(FrameCameraConfigTest, AravisUnknownCameraAndFeatureAtOpenNameTheFileAndKey) {
  auto rig = build("    backend: aravis\n    camera: no-such-camera\n    fake_interface: true\n");
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto st = (*rig)->ccd()->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st), AllOf(HasSubstr("ccd (aravis)"), HasSubstr("rig.yaml:4: devices.ccd.camera"),
                                   HasSubstr("Fake_1")));
  rig = build(
      "    backend: aravis\n    camera: Fake_1\n    fake_interface: true\n    trigger: free_run\n"
      "    features:\n      NoSuchFeature: 3\n");
  ASSERT_TRUE(rig.ok()) << rig.status();
  st = (*rig)->ccd()->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st), AllOf(HasSubstr("rig.yaml:8: devices.ccd.features.NoSuchFeature"),
                                   HasSubstr("no feature 'NoSuchFeature'")));
}
#endif

}  // namespace
}  // namespace mvhsi::drivers
