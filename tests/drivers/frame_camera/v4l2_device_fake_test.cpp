// SPDX-License-Identifier: Apache-2.0
// The fake V4L2 node behaves as the kernel's does where the backend relies on it.
#include "drivers/transport/v4l2_device_fake.h"

#include <gtest/gtest.h>

namespace mvhsi::drivers::transport {
namespace {

using Code = absl::StatusCode;

class FakeV4l2Test : public ::testing::Test {
 protected:
  VirtualClock clock;
  FakeV4l2Camera camera{FakeV4l2Config{}, clock};
  std::unique_ptr<V4l2Device> open() {
    auto d = camera.opener()("/dev/video-fake0");
    EXPECT_TRUE(d.ok()) << d.status();
    return d.ok() ? std::move(*d) : nullptr;
  }
};

TEST_F(FakeV4l2Test, OpensOnlyItsPath) {
  EXPECT_EQ(camera.opener()("/dev/video9").status().code(), Code::kNotFound);
  camera.setBusy(true);
  EXPECT_EQ(camera.opener()("/dev/video-fake0").status().code(), Code::kUnavailable);
}

TEST_F(FakeV4l2Test, SetFormatSnapsToWhatTheDriverHas) {
  auto d = open();
  auto f = d->setFormat({1100, 900, V4L2_PIX_FMT_Y12, 0, 0});  // neither size nor format offered
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->width, 1280u);
  EXPECT_EQ(f->height, 1024u);
  EXPECT_EQ(f->fourcc, uint32_t(V4L2_PIX_FMT_Y16));
  EXPECT_EQ(f->bytes_per_line, 2560u);
}

TEST_F(FakeV4l2Test, StreamsFramesOnePeriodApartWithTheirSequence) {
  auto d = open();
  ASSERT_TRUE(d->setFormat({640, 512, V4L2_PIX_FMT_GREY, 0, 0}).ok());
  ASSERT_EQ(*d->requestBuffers(2), 2);
  ASSERT_TRUE(d->queueBuffer(0).ok());
  ASSERT_TRUE(d->queueBuffer(1).ok());
  ASSERT_TRUE(d->streamOn().ok());
  const auto t0 = clock.now();
  auto b = d->dequeueBuffer(std::chrono::seconds(1));
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->sequence, 0u);
  EXPECT_EQ(clock.now() - t0, std::chrono::milliseconds(33));
  auto bytes = d->mapBuffer(int(b->index));
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ((*bytes)[5 + 640 * 2], fakeV4l2Pixel(V4L2_PIX_FMT_GREY, 5, 2, 0));
  camera.dropFrames(2);
  b = d->dequeueBuffer(std::chrono::seconds(1));
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->sequence, 3u);
}

TEST_F(FakeV4l2Test, NoQueuedBufferOrAStallTimesOut) {
  auto d = open();
  ASSERT_EQ(*d->requestBuffers(1), 1);
  ASSERT_TRUE(d->streamOn().ok());
  const auto t0 = clock.now();
  EXPECT_EQ(d->dequeueBuffer(std::chrono::milliseconds(200)).status().code(), Code::kDeadlineExceeded);
  EXPECT_EQ(clock.now() - t0, std::chrono::milliseconds(200));
  ASSERT_TRUE(d->queueBuffer(0).ok());
  camera.stallFrames(1);
  EXPECT_EQ(d->dequeueBuffer(std::chrono::milliseconds(200)).status().code(), Code::kDeadlineExceeded);
  EXPECT_TRUE(d->dequeueBuffer(std::chrono::milliseconds(200)).ok());
}

TEST_F(FakeV4l2Test, AVanishedNodeFailsEveryCallAndStaysDeadAfterItReappears) {
  auto d = open();
  camera.vanish();
  EXPECT_EQ(d->queryCapabilities().status().code(), Code::kUnavailable);
  EXPECT_TRUE(d->vanished());
  EXPECT_EQ(camera.opener()("/dev/video-fake0").status().code(), Code::kNotFound);
  camera.reappear();
  EXPECT_EQ(d->getFormat().status().code(), Code::kUnavailable);  // the old handle is gone for good
  EXPECT_TRUE(open()->queryCapabilities().ok());
}

TEST_F(FakeV4l2Test, AbsoluteExposureNeedsManualMode) {
  auto d = open();
  EXPECT_EQ(d->setControl(V4L2_CID_EXPOSURE_ABSOLUTE, 50).code(), Code::kPermissionDenied);
  ASSERT_TRUE(d->setControl(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL).ok());
  ASSERT_TRUE(d->setControl(V4L2_CID_EXPOSURE_ABSOLUTE, 50).ok());
  EXPECT_EQ(camera.control(V4L2_CID_EXPOSURE_ABSOLUTE), 50);
  EXPECT_EQ(d->setControl(V4L2_CID_EXPOSURE_ABSOLUTE, 0).code(), Code::kInvalidArgument);  // below minimum
}

}  // namespace
}  // namespace mvhsi::drivers::transport
