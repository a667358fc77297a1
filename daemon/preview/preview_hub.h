// SPDX-License-Identifier: Apache-2.0
// Live preview frames for positioning the subject. One producer thread per source (DSLR live view, CCD),
// running only while someone watches, at the fastest rate any watcher asked for (≤ preview.max_fps). While a
// capture runs the producers leave the cameras alone and the capture's own frames are published instead.
// Frames are 8-bit, downscaled to preview.max_side; CCD frames are shifted from their bit depth to 8 bits,
// so the preview shows the true exposure level (a dark preview means a short exposure, not a bad scale).
//
// A capture's frame is handed over and the capture goes on: the source's thread downscales it and calls the
// subscribers (which encode per stream), outside the hub's lock, so neither slow clients nor encoding delay
// a capture's steps. unsubscribe() waits for a delivery in progress, so a callback never outlives it.
#pragma once

#include <spdlog/logger.h>

#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <thread>

#include "core/base/clock.h"
#include "daemon/config/daemon_config.h"
#include "daemon/devices/device_manager.h"

namespace mvhsi::daemon {

enum class PreviewSourceKind { Dslr, Ccd };

struct PreviewImage {
  cv::Mat bgr8;  // CV_8UC3 or CV_8UC1
  PreviewSourceKind source = PreviewSourceKind::Dslr;
  uint64_t index = 0;
  std::string time;
  double wavelength_nm = 0;
  std::string capture_id;  // set for frames of a running capture
};

class PreviewHub {
 public:
  using Callback = std::function<void(std::shared_ptr<const PreviewImage>)>;

  PreviewHub(DeviceManager& devices, PreviewConfig config, Clock& clock,
             std::shared_ptr<spdlog::logger> logger);
  ~PreviewHub();

  // FailedPrecondition if the rig has no such camera.
  StatusOr<uint64_t> subscribe(PreviewSourceKind source, double fps, Callback callback);
  void unsubscribe(uint64_t token);
  // A frame the sequencer just took (DSLR shot or CCD frame): copied and queued for the source's thread (the
  // newest replaces one not yet delivered); returns at once.
  void publishCaptureFrame(const std::string& capture_id, bool from_dslr, double wavelength_nm,
                           const cv::Mat& image);
  void stop();

  // Downscale to max_side and convert to 8 bits (16-bit data shifted by its significant bits).
  static cv::Mat toPreview(const cv::Mat& image, int bit_depth, int max_side);

 private:
  struct Source;
  struct CaptureFrame;
  void produce(Source& s, std::stop_token stop);
  std::shared_ptr<PreviewImage> liveFrame(Source& s, std::stop_token stop);
  std::shared_ptr<PreviewImage> toImage(Source& s, CaptureFrame frame);
  // Calls the subscribers without the lock held; `lock` holds mutex_ on entry and on return.
  void deliver(Source& s, std::shared_ptr<const PreviewImage> image, std::unique_lock<std::mutex>& lock);

  DeviceManager& devices_;
  PreviewConfig config_;
  Clock& clock_;
  std::shared_ptr<spdlog::logger> log_;
  std::mutex mutex_;
  std::condition_variable_any changed_;  // a capture frame queued, a delivery ended, stop
  std::map<PreviewSourceKind, std::unique_ptr<Source>> sources_;
  uint64_t next_token_ = 1;
  bool stopped_ = false;
};

}  // namespace mvhsi::daemon
