// SPDX-License-Identifier: Apache-2.0
// An in-process V4L2 camera for tests: formats, frame sizes, the exposure / gain controls and mmap
// streaming behave as a UVC node does (the driver snaps sizes to the closest it has, frames come one
// period apart on the injected clock, the sequence counter counts dropped frames), and a test injects the
// faults a real node shows: frames that stop coming, dropped frames, a damaged buffer, the node vanishing
// (ENODEV on every handle, the path gone until it reappears) and the node busy in another application.
#pragma once

#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "drivers/transport/v4l2_device.h"

namespace mvhsi::drivers::transport {

struct FakeV4l2Config {
  std::string path = "/dev/video-fake0";
  std::string card = "Fake USB camera";
  std::string driver = "fake-v4l2";
  uint32_t device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  // Offered formats, in the driver's order: Y16 (16-bit little endian), Y12 (12 bits in 16), GREY, YUYV.
  std::vector<uint32_t> formats = {V4L2_PIX_FMT_Y16, V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV};
  std::vector<cv::Size> sizes = {{1280, 1024}, {640, 512}};
  bool has_exposure = true;  // V4L2_CID_EXPOSURE_ABSOLUTE (100 µs units) and V4L2_CID_EXPOSURE_AUTO
  int64_t exposure_min = 1;
  int64_t exposure_max = 100000;  // 10 s
  int64_t exposure_default = 100;
  bool has_gain = true;  // V4L2_CID_GAIN
  int64_t gain_min = 0;
  int64_t gain_max = 100;
  std::chrono::nanoseconds frame_period = std::chrono::milliseconds(33);  // at exposures shorter than this
};

// The camera behind the node. Pixel (x, y) of frame `sequence` holds (x + y + sequence) modulo the format's
// range (YUYV: in the luma bytes, chroma 128), so a test can check every conversion exactly.
class FakeV4l2Camera {
 public:
  FakeV4l2Camera(FakeV4l2Config config, Clock& clock);
  ~FakeV4l2Camera();
  FakeV4l2Camera(const FakeV4l2Camera&) = delete;
  FakeV4l2Camera& operator=(const FakeV4l2Camera&) = delete;

  // Opens the node (NotFound for another path or while vanished, Unavailable while busy).
  V4l2Opener opener();

  // Faults.
  void vanish();                // unplugged: every handle fails with Unavailable, the path disappears
  void reappear();              // plugged back in (a new node: controls back to their defaults)
  void setBusy(bool busy);      // open() fails as if another application held the node
  void stallFrames(int count);  // the next `count` dequeues wait their whole timeout and get nothing
  void dropFrames(int count);   // the driver loses the next `count` frames (the sequence jumps)
  void damageNextFrame();       // the next frame carries V4L2_BUF_FLAG_ERROR

  // What the backend did.
  int64_t control(uint32_t id) const;
  V4l2Format format() const;
  bool streaming() const;
  int opens() const;
  int queuedBuffers() const;

  struct State;  // shared with the open handles

 private:
  std::shared_ptr<State> state_;
};

// The pixel value the fake writes at (x, y) of frame `sequence` for `fourcc` (luma for YUYV).
uint16_t fakeV4l2Pixel(uint32_t fourcc, int x, int y, uint32_t sequence);

}  // namespace mvhsi::drivers::transport
