// SPDX-License-Identifier: Apache-2.0
// FrameCamera over V4L2 (UVC and scientific USB cameras) through the V4l2Device seam: memory-mapped
// streaming, the format chosen from the bit depth (16 → Y16, 12 → Y12, 8 → GREY, else the luma of YUYV),
// absolute exposure (V4L2_CID_EXPOSURE_ABSOLUTE, 100 µs units, auto exposure off) and V4L2_CID_GAIN.
// V4L2 has no software trigger and no standard hardware trigger, so the camera free-runs: its capabilities
// say free_run only, and a software or hardware trigger mode is refused. V4L2 has no standard binning either
// (binning 1 only); a ROI is cut from the full frame on the host.
#pragma once

#include <atomic>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "drivers/common/device_base.h"
#include "drivers/frame_camera/frame_camera.h"
#include "drivers/frame_camera/mono_pixels.h"
#include "drivers/transport/v4l2_device.h"

namespace mvhsi::drivers {

struct V4l2FrameCameraConfig {
  std::string id = "ccd";
  std::string model = "V4L2 camera";
  std::string path = "/dev/video0";  // the node; /dev/v4l/by-id/… names one camera across replugging
  transport::V4l2Opener opener;      // empty: the kernel's (linuxV4l2Opener)
  uint32_t fourcc = 0;               // force one V4L2 format (V4L2_PIX_FMT_*); 0: chosen from the bit depth
  double gain_raw_per_unit = 1.0;    // V4L2_CID_GAIN = min + (gain - 1) · this (the unit is the driver's)
  int buffer_count = 4;              // the least buffers an acquisition gets
  FrameSettings initial = [] {
    FrameSettings s;
    s.trigger = TriggerMode::FreeRun;
    return s;
  }();
  cv::Size sensor;  // what sensorSize() says before the first open()
  std::chrono::milliseconds pop_slice{50};
  std::string path_key = "camera";  // where the path is in the config, for messages
};

// What the node offers, read at open().
struct V4l2Limits {
  cv::Size sensor;  // the largest frame size of the chosen format
  std::vector<uint32_t> fourccs;
  std::vector<int> bit_depths;
  int64_t exposure_min = 0, exposure_max = 0;  // 100 µs units
  bool has_gain = false;
  int64_t gain_min = 0, gain_max = 0;
};

class V4l2FrameCamera final : public DeviceBase<FrameCamera> {
 public:
  V4l2FrameCamera(V4l2FrameCameraConfig config, Clock& clock);
  ~V4l2FrameCamera() override { close(); }

  cv::Size sensorSize() const override;
  // free_run only; bit depths, exposure and gain limits as open() found them (before: the configured depth).
  FrameCameraCapabilities capabilities() const override;
  StatusOr<FrameSettings> configure(const FrameSettings& settings) override;
  FrameSettings settings() const override;
  Status startAcquisition(int buffer_count = 4) override;
  // Always FailedPrecondition: V4L2 has no software trigger.
  Status trigger() override;
  StatusOr<Frame> waitFrame(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;
  Status stopAcquisition() override;

  V4l2Limits limits() const;

 private:
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override;

  StatusOr<V4l2Limits> readLimits();
  StatusOr<FrameSettings> apply(const V4l2Limits& limits, const FrameSettings& wanted);
  StatusOr<uint32_t> chooseFormat(const V4l2Limits& limits, int bit_depth) const;
  // Unavailable errors from a vanished node make the device Disconnected and release the node. Needs io_.
  Status deviceError(const Status& status);
  StatusOr<Frame> toFrame(const transport::V4l2Dequeued& buffer, std::span<const uint8_t> bytes);
  void registerProperties();

  const V4l2FrameCameraConfig config_;
  Clock& clock_;

  std::mutex io_;  // the node and its buffers
  std::unique_ptr<transport::V4l2Device> device_;
  std::vector<std::span<const uint8_t>> buffers_;

  mutable std::mutex mutex_;  // the cached state below
  FrameSettings settings_;
  V4l2Limits limits_;
  transport::V4l2Format format_;
  std::string card_, driver_;
  bool acquiring_ = false;
  std::optional<uint32_t> first_sequence_;  // the driver's sequence of frame 0 of this acquisition
  uint32_t last_sequence_ = 0;
  uint64_t dropped_ = 0;     // frames the driver's sequence skipped
  uint64_t damaged_ = 0;     // buffers flagged V4L2_BUF_FLAG_ERROR or short
  StreamStatistics stream_;  // of this acquisition
};

}  // namespace mvhsi::drivers
