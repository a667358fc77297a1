// SPDX-License-Identifier: Apache-2.0
// The daemon's RunRig: a run's captures are the capture controller's own (catalogue, manifest, processing),
// its probes go through RigProbe, its scene through the simulated rig's SimWorld. Processing results are
// read from processed/results.json on a worker thread (the event hub's callbacks must not block).
#pragma once

#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "daemon/controller/capture_controller.h"
#include "daemon/protocol/rig_probe.h"
#include "daemon/protocol/run_rig.h"

namespace mvhsi::daemon::protocol {

// The `id` of an mvhsi calibration file ("cal-…"), "" when there is none or it has no id.
std::string calibrationId(const std::filesystem::path& calibration_file);

class ControllerRunRig final : public RunRig {
 public:
  ControllerRunRig(CaptureController& controller, DeviceManager& devices, CaptureStore& store,
                   const SequencerConfig& config, std::string calibration_id);
  ~ControllerRunRig() override;

  RigIdentity identity() const override;
  Status claim(const std::string& run_id, const std::string& description) override;
  void release(const std::string& run_id) override;
  StatusOr<CaptureOutcome> capture(const CaptureRequest& request, const Stop& stop,
                                   std::function<void(const ProcessingResult&)> processed) override;
  void cancelProcessing(const std::vector<std::string>& capture_ids, const std::string& reason) override;
  std::vector<LostDevice> lostDevices(const CaptureSpec& spec) override { return probe_.lostDevices(spec); }
  StatusOr<double> darkLevel(double exposure_s, std::stop_token cancel) override {
    return probe_.darkLevel(exposure_s, cancel);
  }
  StatusOr<cv::Mat> probeFrame(const CaptureSpec& spec, double wavelength_nm, double exposure_s,
                               std::stop_token cancel) override {
    return probe_.frame(spec, wavelength_nm, exposure_s, cancel);
  }
  Status loadScene(const SceneSetup& scene) override;
  void holdSceneTime(bool hold) override;
  std::optional<double> sceneTimeS() const override;

 private:
  struct Finished {  // a capture's processing ended: read its results off the hub's thread
    uint64_t token = 0;
    std::string capture_id, state, error;
    std::function<void(const ProcessingResult&)> processed;
  };
  void resultsThread(std::stop_token stop);

  CaptureController& controller_;
  DeviceManager& devices_;
  CaptureStore& store_;
  RigProbe probe_;
  std::string calibration_id_;

  std::mutex mutex_;
  std::condition_variable_any cv_;
  std::deque<Finished> finished_;
  std::jthread results_thread_;
};

}  // namespace mvhsi::daemon::protocol
