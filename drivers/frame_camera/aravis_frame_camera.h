// SPDX-License-Identifier: Apache-2.0
// FrameCamera over Aravis 0.8: GigE Vision and USB3 Vision cameras through their GenICam features.
//
// Threads: Aravis' GenICam tree is not thread-safe, so every control call (features, start/stop, trigger)
// holds control_; frames are popped from the stream's own thread-safe queue without it, in short slices so a
// cancel or a lost camera is noticed at once. Getters read what open()/configure() cached and never touch
// the camera. A camera that stops answering (Aravis' control-lost signal, a failed register read after a
// frame timeout, a GVCP timeout) makes the device Disconnected: every call is Unavailable at once, and its
// Aravis objects are released on a background thread (on a dead camera each GVCP write takes seconds to time
// out), so close() is bounded. open() reconnects without restarting the daemon.
#pragma once

#include <atomic>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "core/base/clock.h"
#include "drivers/common/device_base.h"
#include "drivers/frame_camera/aravis_block_id.h"
#include "drivers/frame_camera/aravis_session.h"
#include "drivers/frame_camera/aravis_settings.h"
#include "drivers/frame_camera/aravis_stream.h"
#include "drivers/frame_camera/frame_camera.h"

namespace mvhsi::drivers {

struct AravisFrameCameraConfig {
  std::string id = "ccd";
  std::string model = "GenICam camera (Aravis)";  // shown until open() reads the camera's own
  aravis::ConnectOptions connect;                 // connect.camera: Aravis id, serial or address
  aravis::SettingsOptions settings;
  aravis::StreamOptions stream;  // stream.buffer_count: the least buffers a free-run acquisition gets
  // Features written at open() after the reset and before the settings ("GevSCPD" → "2000"): vendor
  // features this backend does not know. A feature the camera lacks fails open() naming it.
  std::vector<std::pair<std::string, std::string>> features;
  FrameSettings initial;  // applied at every open()
  cv::Size sensor;        // what sensorSize() says before the first open() (then the camera's own)
  // Where the keys are, for messages ("aravis-ccd.yaml:14: devices.ccd.camera").
  std::string camera_key = "camera";
  std::string features_key = "features";
  std::chrono::milliseconds close_timeout{1000};  // close() waits at most this for Aravis to let go
  std::chrono::milliseconds pop_slice{50};        // cancel / disconnect latency of waitFrame
};

class AravisFrameCamera final : public DeviceBase<FrameCamera> {
 public:
  AravisFrameCamera(AravisFrameCameraConfig config, Clock& clock);
  ~AravisFrameCamera() override;

  cv::Size sensorSize() const override;
  // Before the first open(): every trigger mode, the configured bit depth and no limits (the camera says).
  FrameCameraCapabilities capabilities() const override;
  StatusOr<FrameSettings> configure(const FrameSettings& settings) override;
  FrameSettings settings() const override;
  Status startAcquisition(int buffer_count = 4) override;
  Status trigger() override;
  StatusOr<Frame> waitFrame(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;
  Status stopAcquisition() override;

  // Aravis' counters of the running (or last) stream.
  aravis::StreamCounters streamCounters() const;
  // What the camera allows; empty before the first open().
  aravis::CameraLimits limits() const;

 private:
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override;

  Status connectAndConfigure(const std::stop_token& cancel);
  void onControlLost();
  // Marks the device Disconnected, hands the Aravis objects to the teardown thread and returns `cause`
  // as Unavailable. Needs control_.
  Status lose(const Status& cause);
  // Moves the session and stream to a background thread that releases them. Needs control_.
  std::shared_future<void> retire();
  // Fails with Unavailable when the camera is gone (also when control-lost fired since the last call).
  Status requireConnected();
  // The Unavailable error of a lost camera (retiring its session). Takes control_.
  Status lostError();
  Status controlError(const Status& status);
  // The stream for an acquisition: the last one when it fits, else a new one. Needs control_.
  StatusOr<std::shared_ptr<aravis::Stream>> streamFor(int buffer_count, bool free_run);
  StatusOr<Frame> toFrame(aravis::ReceivedBuffer& buffer, uint64_t index);
  // Adds an ended acquisition's packet counters to the transport statistics.
  void countAcquisition(const aravis::StreamCounters& counters);
  void registerProperties();

  const AravisFrameCameraConfig config_;
  Clock& clock_;

  // Aravis' heartbeat thread reaches the camera through this until the destructor disarms it: a session
  // still being released on a detached teardown thread may emit control-lost after the camera is gone.
  struct LostRelay {
    std::mutex mutex;
    AravisFrameCamera* camera = nullptr;  // mutex
  };
  const std::shared_ptr<LostRelay> lost_relay_ = std::make_shared<LostRelay>();

  std::mutex control_;  // every call into the ArvCamera / its GenICam tree
  std::unique_ptr<aravis::Session> session_;
  std::jthread teardown_;              // holds no reference to this object, so the destructor may detach it
  std::shared_future<void> released_;  // set when teardown_ has let go of the last session and stream

  mutable std::mutex mutex_;  // the cached state below
  // The stream of this (or the last) acquisition, kept for the next one; waitFrame holds a reference while
  // it pops.
  std::shared_ptr<aravis::Stream> stream_;
  aravis::StreamCounters baseline_;       // stream_'s counters when the acquisition started
  aravis::StreamCounters last_counters_;  // of the last acquisition, once its stream is gone
  FrameSettings settings_;
  aravis::CameraLimits limits_;
  aravis::BlockIdUnwrapper unwrapper_;
  std::vector<Clock::WallTime> trigger_times_;  // host time of each software trigger of this acquisition
  bool acquiring_ = false;
  double temperature_c_ = 0;  // DeviceTemperature at the start of the acquisition (0 if the camera has none)
  std::string vendor_, model_, serial_, firmware_, transport_;
  int packet_size_ = 0;
  std::atomic<bool> lost_{false};  // set by Aravis' control-lost signal
};

}  // namespace mvhsi::drivers
