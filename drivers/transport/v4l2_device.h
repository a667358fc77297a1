// SPDX-License-Identifier: Apache-2.0
// The V4L2 seam: the few ioctls a frame camera needs (capabilities, formats, controls, mmap streaming), one
// method each, so the backend runs on the same path against the kernel (LinuxV4l2Device) and the in-process
// fake (tests). Errors: Unavailable when the node vanished (ENODEV, EIO: unplugged; every later call is
// Unavailable too) or is busy, NotFound for a missing node or control, InvalidArgument for a value the
// driver refuses, DeadlineExceeded when no frame arrives in time. Messages start with the node's path.
#pragma once

#include <linux/videodev2.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::drivers::transport {

struct V4l2Capabilities {
  std::string driver;  // "uvcvideo"
  std::string card;    // the camera's name
  std::string bus_info;
  uint32_t device_caps = 0;  // V4L2_CAP_* of this node
  bool canCapture() const { return (device_caps & V4L2_CAP_VIDEO_CAPTURE) != 0; }
  bool canStream() const { return (device_caps & V4L2_CAP_STREAMING) != 0; }
};

struct V4l2FormatDescription {
  uint32_t fourcc = 0;  // V4L2_PIX_FMT_*
  std::string description;
  bool compressed = false;
};

// Single-planar capture format (VIDIOC_G_FMT / S_FMT).
struct V4l2Format {
  uint32_t width = 0;
  uint32_t height = 0;
  uint32_t fourcc = 0;
  uint32_t bytes_per_line = 0;  // set by the driver
  uint32_t size_image = 0;      // set by the driver
};

struct V4l2ControlInfo {
  uint32_t id = 0;
  std::string name;
  uint32_t type = 0;  // V4L2_CTRL_TYPE_*
  int64_t minimum = 0;
  int64_t maximum = 0;
  int64_t step = 1;
  int64_t default_value = 0;
  uint32_t flags = 0;  // V4L2_CTRL_FLAG_*
  bool disabled() const { return (flags & V4L2_CTRL_FLAG_DISABLED) != 0; }
};

// A dequeued buffer (VIDIOC_DQBUF).
struct V4l2Dequeued {
  uint32_t index = 0;
  uint32_t bytes_used = 0;
  uint32_t sequence = 0;                  // the driver's frame counter; a gap is a frame it dropped
  uint32_t flags = 0;                     // V4L2_BUF_FLAG_* (ERROR: the data is damaged)
  std::chrono::nanoseconds timestamp{0};  // CLOCK_MONOTONIC when flags say TIMESTAMP_MONOTONIC
};

class V4l2Device {
 public:
  virtual ~V4l2Device() = default;
  V4l2Device(const V4l2Device&) = delete;
  V4l2Device& operator=(const V4l2Device&) = delete;

  virtual const std::string& path() const = 0;

  virtual StatusOr<V4l2Capabilities> queryCapabilities() = 0;
  virtual StatusOr<std::vector<V4l2FormatDescription>> enumFormats() = 0;
  // Frame sizes for `fourcc`: the discrete list, or the largest of a stepwise / continuous range.
  virtual StatusOr<std::vector<V4l2Format>> enumFrameSizes(uint32_t fourcc) = 0;
  virtual StatusOr<V4l2Format> getFormat() = 0;
  // The driver may adjust the request; the result is what it chose.
  virtual StatusOr<V4l2Format> setFormat(const V4l2Format& format) = 0;

  // NotFound when the node has no such control.
  virtual StatusOr<V4l2ControlInfo> queryControl(uint32_t id) = 0;
  virtual StatusOr<int64_t> getControl(uint32_t id) = 0;
  virtual Status setControl(uint32_t id, int64_t value) = 0;

  // VIDIOC_REQBUFS with memory-mapped buffers; returns the count the driver allocated. 0 frees them (and
  // unmaps what mapBuffer mapped).
  virtual StatusOr<int> requestBuffers(int count) = 0;
  // The mapped memory of buffer `index` (VIDIOC_QUERYBUF + mmap), valid until requestBuffers(0) or close.
  virtual StatusOr<std::span<const uint8_t>> mapBuffer(int index) = 0;
  virtual Status queueBuffer(int index) = 0;
  // Waits up to `timeout` for a filled buffer: DeadlineExceeded if none, Unavailable if the node vanished.
  virtual StatusOr<V4l2Dequeued> dequeueBuffer(std::chrono::nanoseconds timeout) = 0;
  virtual Status streamOn() = 0;
  virtual Status streamOff() = 0;

  // True once the node has vanished (ENODEV); it must then be reopened.
  virtual bool vanished() const = 0;

 protected:
  V4l2Device() = default;
};

// Opens a node by path: the kernel one in production, fakes in tests.
using V4l2Opener = std::function<StatusOr<std::unique_ptr<V4l2Device>>(const std::string& path)>;

// The opener for real nodes (LinuxV4l2Device).
V4l2Opener linuxV4l2Opener();

// "Y16 ", "GREY", "YUYV".
std::string fourccName(uint32_t fourcc);

}  // namespace mvhsi::drivers::transport
