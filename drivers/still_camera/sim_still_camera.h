// SPDX-License-Identifier: Apache-2.0
// Simulated DSLR (default: Pentax K-x, 4288×2848) shooting through the mirror tube. Settings snap to the
// camera's stops (ISO full stops 100–6400, shutter and aperture in 1/3 stops). capture() takes
// shutter lag + shutter + transfer; the picture comes from the rig's SimWorld renderer. Faults (sim_fault*):
// timeout, disconnect, bad_frame (a corrupt download), counted per capture.
#pragma once

#include <mutex>
#include <optional>

#include "drivers/simulation/sim_device.h"
#include "drivers/still_camera/still_camera.h"

namespace mvhsi::drivers {

struct SimStillCameraConfig : simulation::SimDeviceConfig {
  SimStillCameraConfig() : SimDeviceConfig("dslr", "Pentax K-x (simulated)", "SIM-DSLR-0001") {}
  cv::Size image_size{4288, 2848};
  int bit_depth = 8;             // 8 or 16 bits per channel in the RGB image
  double shutter_lag_ms = 80.0;  // from the capture command to the shutter opening
  double transfer_ms = 1200.0;   // download of a full-resolution image over USB 2.0
  double live_view_ms = 100.0;   // one live-view frame (~10 fps)
  double timeout_ms = 5000.0;    // how long a simulated timeout takes to be noticed
  std::string bayer_pattern = "RGGB";
  StillSettings initial;
};

class SimStillCamera final : public simulation::SimDevice<StillCamera> {
 public:
  SimStillCamera(SimStillCameraConfig config, simulation::SimWorld& world, Clock& clock);
  ~SimStillCamera() override { close(); }

  cv::Size imageSize() const override { return config_.image_size; }
  StatusOr<StillSettings> configure(const StillSettings& settings) override;
  StillSettings settings() const override;
  Status expose(std::stop_token cancel = {}) override;
  StatusOr<StillImage> download() override;
  std::optional<Clock::TimePoint> pictureReadyAt() const override;
  StatusOr<cv::Mat> liveViewFrame(int max_side = 640) override;

  // Supported ranges (what configure() rejects with OutOfRange outside of).
  static constexpr int kMinIso = 100, kMaxIso = 6400;
  static constexpr double kMinShutterS = 1.0 / 6000, kMaxShutterS = 30.0;
  static constexpr double kMinAperture = 3.5, kMaxAperture = 22.0;

 private:
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override {}
  StatusOr<StillSettings> snap(const StillSettings& settings) const;
  StillImage develop(cv::Mat rgb, const StillSettings& s, Clock::WallTime captured_at);
  void registerProperties();
  Status setSetting(const std::function<void(StillSettings&)>& change);

  const SimStillCameraConfig config_;
  mutable std::mutex mutex_;
  StillSettings settings_;
  uint64_t shots_ = 0;
  struct Picture {  // taken, not yet downloaded
    simulation::StillRequest request;
    Clock::WallTime captured_at{};
    Clock::TimePoint transferred_at{};
    bool corrupt = false;
  };
  std::optional<Picture> pending_;
};

}  // namespace mvhsi::drivers
