// SPDX-License-Identifier: Apache-2.0
// Simulated cooled CCD (default: Hamamatsu C4742-80-12AG, 1344×1024, 12 bit). Frames come from the rig's
// SimWorld renderer with the optical path at the start of the exposure. Timing: a frame is ready
// exposure + readout after its trigger (readout scales with the rows read); free-run frames follow each
// other every max(exposure, readout); hardware-trigger frames start at rising edges of trigger_input_line on
// the SimWorld edge bus. Faults (sim_fault*): timeout, disconnect, bad_frame, counted per frame.
#pragma once

#include <deque>
#include <memory>
#include <mutex>
#include <optional>

#include "drivers/frame_camera/frame_camera.h"
#include "drivers/simulation/sim_device.h"

namespace mvhsi::drivers {

struct SimFrameCameraConfig : simulation::SimDeviceConfig {
  SimFrameCameraConfig() : SimDeviceConfig("ccd", "Hamamatsu C4742-80-12AG (simulated)", "SIM-CCD-0001") {}
  cv::Size sensor{1344, 1024};
  int native_bit_depth = 12;  // 12 or 16: the deepest frames the sensor gives
  double min_exposure_s = 1e-5;
  double max_exposure_s = 10.0;
  double max_gain = 10.0;
  double readout_ms = 110.0;  // full-frame readout + transfer (C4742-80: ~9 fps)
  double sensor_temperature_c = -30.0;
  std::string trigger_input_line = "ccd_trigger";            // hardware trigger input (edge bus)
  std::string exposure_output_line = "ccd_exposure_active";  // rising edge at every exposure start
  FrameSettings initial;                                     // settings at open()
};

class SimFrameCamera final : public simulation::SimDevice<FrameCamera> {
 public:
  SimFrameCamera(SimFrameCameraConfig config, simulation::SimWorld& world, Clock& clock);
  ~SimFrameCamera() override { close(); }

  cv::Size sensorSize() const override { return config_.sensor; }
  FrameCameraCapabilities capabilities() const override;
  StatusOr<FrameSettings> configure(const FrameSettings& settings) override;
  FrameSettings settings() const override;
  Status startAcquisition(int buffer_count = 4) override;
  Status trigger() override;
  Status waitExposureEnd(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;
  StatusOr<Frame> waitFrame(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;
  Status stopAcquisition() override;

 private:
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override;
  StatusOr<FrameSettings> validate(const FrameSettings& settings) const;
  Clock::Duration readoutTime(const FrameSettings& s) const;
  void registerProperties();
  Status setSetting(const std::function<void(FrameSettings&)>& change);

  const SimFrameCameraConfig config_;

  mutable std::mutex mutex_;
  FrameSettings settings_;
  bool acquiring_ = false;
  uint64_t next_index_ = 0;
  struct Exposure {  // what the sensor saw when an exposure started
    Clock::TimePoint start{};
    Clock::WallTime wall_start{};
    simulation::OpticalPath path;
    simulation::Target target = simulation::Target::Scene;
    double scene_time_s = 0;
  };
  Exposure beginExposure(Clock::TimePoint start);
  struct Start {  // when the next frame's exposure starts
    Clock::TimePoint at{};
    uint64_t index = 0;
    std::optional<Exposure> exposure{};  // known once it started
  };
  std::optional<Start> scheduledStart(const FrameSettings& s);
  StatusOr<std::optional<Clock::TimePoint>> waitTriggerEdge(const FrameSettings& s, Clock::TimePoint deadline,
                                                            std::stop_token cancel);
  StatusOr<cv::Mat> render(const FrameSettings& s, const Start& start);
  StatusOr<Frame> readOut(const FrameSettings& s, const Start& start, cv::Mat pixels, bool corrupt);
  static constexpr double kMaxTriggerDelayS = 1.0;
  std::deque<Exposure> pending_triggers_;  // software-triggered exposures not yet read out
  Clock::TimePoint acquisition_start_{};
  int buffer_count_ = 4;
  uint64_t edges_seen_ = 0;
  StreamStatistics stream_;
};

}  // namespace mvhsi::drivers
