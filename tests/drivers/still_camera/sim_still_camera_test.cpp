// SPDX-License-Identifier: Apache-2.0
#include "drivers/still_camera/sim_still_camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/drivers/sim_fixture.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

class SimStillCameraTest : public testing::SimFixture {
 protected:
  void SetUp() override {
    config_.image_size = cv::Size(858, 570);  // 1/5 of the K-x: same code path, faster tests
    camera_ = std::make_unique<SimStillCamera>(config_, world_, clock_);
    ASSERT_TRUE(camera_->open().ok());
  }
  SimStillCameraConfig config_;
  std::unique_ptr<SimStillCamera> camera_;
};

TEST_F(SimStillCameraTest, SnapsSettingsToTheCamerasStops) {
  auto s =
      camera_->configure(StillSettings{.iso = 250, .shutter_s = 1.0 / 55, .aperture_f = 7.5, .raw = false});
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->iso, 200);
  EXPECT_DOUBLE_EQ(s->shutter_s, 1.0 / 60);
  EXPECT_DOUBLE_EQ(s->aperture_f, 7.1);
  auto bad = camera_->configure(StillSettings{.iso = 12800});
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_THAT(messageOf(bad.status()), HasSubstr("dslr (sim): ISO 12800"));
}

TEST_F(SimStillCameraTest, CaptureTakesLagShutterAndTransferAndReturnsTheImage) {
  ASSERT_TRUE(camera_->configure(StillSettings{.iso = 200, .shutter_s = 0.5, .aperture_f = 8}).ok());
  const auto t0 = clock_.now();
  auto img = camera_->capture();
  ASSERT_TRUE(img.ok()) << img.status();
  EXPECT_EQ(clock_.now() - t0, 80ms + 500ms + 1200ms);
  EXPECT_EQ(img->rgb.size(), config_.image_size);
  EXPECT_EQ(img->rgb.type(), CV_8UC3);
  EXPECT_EQ(img->bit_depth, 8);
  EXPECT_DOUBLE_EQ(img->settings.shutter_s, 0.5);
  EXPECT_FALSE(img->raw.has_value());
  EXPECT_EQ(img->metadata.at("camera_serial"), "SIM-DSLR-0001");
}

TEST_F(SimStillCameraTest, SixteenBitAndRawMosaic) {
  config_.bit_depth = 16;
  SimStillCamera cam16(config_, world_, clock_);
  ASSERT_TRUE(cam16.open().ok());
  ASSERT_TRUE(cam16.properties().set("raw", true).ok());
  auto img = cam16.capture();
  ASSERT_TRUE(img.ok());
  EXPECT_EQ(img->rgb.type(), CV_16UC3);
  ASSERT_TRUE(img->raw.has_value());
  EXPECT_EQ(img->raw->type(), CV_16UC1);
  EXPECT_EQ(img->bayer_pattern, "RGGB");
  // R site (0,0) of the mosaic holds the red channel (index 2 in B,G,R) scaled to 12 bits.
  const int cx = config_.image_size.width / 2 & ~1, cy = config_.image_size.height / 2 & ~1;
  EXPECT_NEAR(img->raw->at<uint16_t>(cy, cx), img->rgb.at<cv::Vec3w>(cy, cx)[2] * 4095.0 / 65535.0, 0.5);
}

TEST_F(SimStillCameraTest, WhiteTileIsBrighterThanTheScene) {
  auto scene = camera_->capture();
  world_.setTarget(simulation::Target::WhiteReference);
  auto white = camera_->capture();
  ASSERT_TRUE(scene.ok() && white.ok());
  const cv::Rect centre(config_.image_size.width / 2 - 50, config_.image_size.height / 2 - 50, 100, 100);
  EXPECT_GT(cv::mean(white->rgb(centre))[1], 1.5 * cv::mean(scene->rgb(centre))[1]);
}

TEST_F(SimStillCameraTest, CancelBeforeTheShutterAborts) {
  std::stop_source stop;
  stop.request_stop();
  EXPECT_EQ(camera_->capture(stop.get_token()).status().code(), absl::StatusCode::kAborted);
}

TEST_F(SimStillCameraTest, InjectedFaults) {
  ASSERT_TRUE(camera_->properties().set("sim_fault", std::string("bad_frame")).ok());
  EXPECT_EQ(camera_->capture().status().code(), absl::StatusCode::kDataLoss);
  ASSERT_TRUE(camera_->properties().set("sim_fault", std::string("timeout")).ok());
  EXPECT_EQ(camera_->capture().status().code(), absl::StatusCode::kDeadlineExceeded);
  ASSERT_TRUE(camera_->properties().set("sim_fault", std::string("disconnect")).ok());
  EXPECT_EQ(camera_->capture().status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(camera_->state(), DeviceState::Disconnected);
  EXPECT_EQ(camera_->liveViewFrame().status().code(), absl::StatusCode::kUnavailable);
}

TEST_F(SimStillCameraTest, LiveViewIsDownscaled) {
  auto lv = camera_->liveViewFrame(320);
  ASSERT_TRUE(lv.ok());
  EXPECT_EQ(lv->cols, 320);
  EXPECT_EQ(lv->type(), CV_8UC3);
}

TEST_F(SimStillCameraTest, ExposeReturnsWhenTheShutterClosedAndDownloadWhenTheTransferEnded) {
  ASSERT_TRUE(camera_->configure(StillSettings{.iso = 200, .shutter_s = 0.5, .aperture_f = 8}).ok());
  const auto t0 = clock_.now();
  ASSERT_TRUE(camera_->expose().ok());
  EXPECT_EQ(clock_.now() - t0, 80ms + 500ms);
  EXPECT_EQ(camera_->expose().code(), absl::StatusCode::kFailedPrecondition);  // not downloaded yet
  clock_.advance(1s);  // other work while the camera transfers
  auto img = camera_->download();
  ASSERT_TRUE(img.ok()) << img.status();
  EXPECT_EQ(clock_.now() - t0, 80ms + 500ms + 1200ms);  // the transfer ran meanwhile
  EXPECT_EQ(camera_->state(), DeviceState::Ready);
  EXPECT_EQ(camera_->download().status().code(), absl::StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace mvhsi::drivers
