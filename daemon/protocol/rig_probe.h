// SPDX-License-Identifier: Apache-2.0
// The suspenders' measurements on the rig, between a run's captures: which devices a stage needs are gone,
// the level of a dark frame (every light off: what stray room light adds), and one frame of the subject in
// one band (for motion). Each probe takes the cameras as a capture does (acquisition lock, capture-active
// flag) and leaves the lights and the CCD's settings as it found them.
#pragma once

#include <opencv2/core.hpp>
#include <stop_token>
#include <vector>

#include "daemon/config/daemon_config.h"
#include "daemon/devices/device_manager.h"
#include "daemon/protocol/run_rig.h"

namespace mvhsi::daemon::protocol {

class RigProbe {
 public:
  RigProbe(DeviceManager& devices, const SequencerConfig& config) : devices_(devices), config_(config) {}

  std::vector<LostDevice> lostDevices(const CaptureSpec& spec);
  StatusOr<double> darkLevel(double exposure_s, std::stop_token cancel);
  StatusOr<cv::Mat> frame(const CaptureSpec& spec, double wavelength_nm, double exposure_s,
                          std::stop_token cancel);

 private:
  // Runs `probe` holding the cameras, restoring the lights and the CCD settings afterwards.
  template <typename F>
  auto holding(F&& probe) -> decltype(probe());
  StatusOr<drivers::Frame> snap(double exposure_s, std::stop_token cancel);
  Status lightsOff(std::stop_token cancel);

  DeviceManager& devices_;
  SequencerConfig config_;
};

}  // namespace mvhsi::daemon::protocol
