// SPDX-License-Identifier: Apache-2.0
// The preview hub on the simulated rig: a capture's frames are handed over without waiting for the watchers
// (a watcher stuck in its callback does not hold up a capture), and unsubscribe() returns only after a
// delivery in progress has ended.
#include "daemon/preview/preview_hub.h"

#include <gtest/gtest.h>

#include <future>
#include <latch>

#include "tests/daemon/daemon_fixture.h"

namespace mvhsi::daemon {
namespace {

using namespace std::chrono_literals;

class PreviewHubTest : public testing::DaemonFixture {
 protected:
  void SetUp() override {
    DaemonFixture::SetUp();
    PreviewConfig pc = config_.preview;
    pc.max_side = 64;
    hub_ = std::make_unique<PreviewHub>(*devices_, pc, clock_, log_);
  }
  void TearDown() override {
    controller_.reset();
    hub_.reset();
    DaemonFixture::TearDown();
  }
  // A watcher of the CCD that blocks in its callback on the first capture frame until released.
  struct StuckWatcher {
    std::latch entered{1}, release{1};
    std::atomic<int> capture_frames{0};
    std::shared_ptr<const PreviewImage> first;
    PreviewHub::Callback callback() {
      return [this](std::shared_ptr<const PreviewImage> img) {
        if (img->capture_id.empty()) return;  // live view
        if (capture_frames++ == 0) {
          first = img;
          entered.count_down();
          release.wait();
        }
      };
    }
  };

  std::unique_ptr<PreviewHub> hub_;
};

TEST_F(PreviewHubTest, ACaptureFrameIsHandedOverWhileAWatcherIsStuck) {
  StuckWatcher w;
  auto token = hub_->subscribe(PreviewSourceKind::Ccd, 1.0, w.callback());
  ASSERT_TRUE(token.ok()) << token.status();
  cv::Mat frame(256, 336, CV_16UC1, cv::Scalar(4095));  // full scale of the 12-bit sim CCD
  const auto publish = [&] { hub_->publishCaptureFrame("20261224T120000Z-abcdef", false, 560, frame); };
  publish();
  w.entered.wait();  // the watcher now sits in its callback
  auto second = std::async(std::launch::async, publish);
  EXPECT_EQ(second.wait_for(10s), std::future_status::ready) << "publishCaptureFrame waited for a watcher";
  w.release.count_down();
  second.wait();
  EXPECT_EQ(w.first->capture_id, "20261224T120000Z-abcdef");
  EXPECT_EQ(w.first->wavelength_nm, 560);
  EXPECT_EQ(std::max(w.first->bgr8.cols, w.first->bgr8.rows), 64);
  EXPECT_EQ(w.first->bgr8.depth(), CV_8U);
  hub_->unsubscribe(*token);
}

TEST_F(PreviewHubTest, UnsubscribeWaitsForADeliveryInProgress) {
  StuckWatcher w;
  auto token = hub_->subscribe(PreviewSourceKind::Ccd, 1.0, w.callback());
  ASSERT_TRUE(token.ok());
  hub_->publishCaptureFrame("20261224T120000Z-abcdef", false, 520,
                            cv::Mat(256, 336, CV_16UC1, cv::Scalar(100)));
  w.entered.wait();
  auto gone = std::async(std::launch::async, [&] { hub_->unsubscribe(*token); });
  EXPECT_EQ(gone.wait_for(300ms), std::future_status::timeout) << "unsubscribe returned during a delivery";
  w.release.count_down();
  EXPECT_EQ(gone.wait_for(10s), std::future_status::ready);
  const int delivered = w.capture_frames;
  hub_->publishCaptureFrame("20261224T120000Z-abcdef", false, 540,
                            cv::Mat(256, 336, CV_16UC1, cv::Scalar(100)));
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(w.capture_frames, delivered) << "a callback ran after unsubscribe returned";
}

// Through the controller: the capture's CCD frames reach a watcher that is stuck on the first of them, and
// the capture still finishes.
TEST_F(PreviewHubTest, ACaptureFinishesWhileItsPreviewWatcherIsStuck) {
  controller_.reset();
  controller_ =
      std::make_unique<CaptureController>(*devices_, *store_, *catalogue_, config_, clock_, log_, hub_.get());
  StuckWatcher w;
  auto token = hub_->subscribe(PreviewSourceKind::Ccd, 1.0, w.callback());
  ASSERT_TRUE(token.ok());
  testing::EventLog log;
  uint64_t events = 0;
  auto id = controller_->start(request(), true, log.callback(), &events);
  ASSERT_TRUE(id.ok()) << id.status();
  EXPECT_TRUE(log.waitFor(DaemonEvent::Type::CaptureFinished));
  EXPECT_EQ(log.events().back().state, "complete");
  w.entered.wait();  // it did get the capture's first CCD frame
  EXPECT_EQ(w.first->capture_id, *id);
  w.release.count_down();
  controller_->events().unsubscribe(events);
  hub_->unsubscribe(*token);
}

}  // namespace
}  // namespace mvhsi::daemon
