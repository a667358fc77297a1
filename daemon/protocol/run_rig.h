// SPDX-License-Identifier: Apache-2.0
// What a protocol run needs of the daemon: the rig for itself, normal captures (catalogue, manifest,
// processing) tagged with the run, the processing results, probes for the suspenders and, on a simulated rig,
// the scene and its clock. controller_run_rig.h implements it over the capture controller and the devices;
// tests give the runner a fake.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "daemon/protocol/protocol.h"
#include "daemon/sequencer/sequencer.h"

namespace mvhsi::daemon::protocol {

struct CaptureOutcome {
  std::string capture_id;
  std::string state;  // complete | aborted | failed
  std::string error;
  absl::StatusCode code = absl::StatusCode::kOk;  // of the failure (Unavailable: a device was lost)
  bool processing_queued = false;
  std::string started_at, finished_at;
  std::optional<double> scene_time_s;           // simulated rigs: the scene time at the capture's start
  std::optional<double> sweep_middle_offset_s;  // from the start to the middle of the spectral sweep
};

// A capture's processing ended: its state and, when complete, processed/results.json.
struct ProcessingResult {
  std::string capture_id;
  std::string state;  // complete | failed | interrupted | cancelled
  std::string error;
  nlohmann::json results;  // processed/results.json (complete only)
};

// A device a stage needs that is not answering.
struct LostDevice {
  std::string role;
  std::string error;
};

struct RigIdentity {
  std::string name, config_sha256, calibration_id;
  bool simulated = false;      // a SimWorld exists (scenes can be loaded)
  bool all_simulated = false;  // every device is simulated (ack-all and time scaling are allowed)
  std::string renderer;
};

class RunRig {
 public:
  virtual ~RunRig() = default;

  virtual RigIdentity identity() const = 0;
  // The run takes the rig: until release() other clients' captures, property writes (except the
  // settable-while-busy ones) and scene loads are refused, naming `description`. FailedPrecondition while a
  // capture runs or another run holds it.
  virtual Status claim(const std::string& run_id, const std::string& description) = 0;
  virtual void release(const std::string& run_id) = 0;

  // Runs one capture to its end. A refused request (nothing created) is an error status; a capture that ran
  // returns its outcome, whatever its state. `stop` ends it early: abort() cuts the running step short,
  // finishAfterStep() lets it finish (SIGTERM). `processed` is called (from another thread) when its
  // processing ended, if any was queued.
  struct Stop {
    std::stop_token abort;
    std::stop_token after_step;
  };
  virtual StatusOr<CaptureOutcome> capture(const CaptureRequest& request, const Stop& stop,
                                           std::function<void(const ProcessingResult&)> processed) = 0;
  // Removes queued processing of these captures and stops the running one among them.
  virtual void cancelProcessing(const std::vector<std::string>& capture_ids, const std::string& reason) = 0;

  // Suspender probes. Devices the mode needs that are gone (each is reopened first: a replugged one is back).
  virtual std::vector<LostDevice> lostDevices(const CaptureSpec& spec) = 0;
  // Mean level (DN) of one CCD frame with every light off.
  virtual StatusOr<double> darkLevel(double exposure_s, std::stop_token cancel) = 0;
  // One CCD frame of the subject in one band (lights as for a capture), for motion checks.
  virtual StatusOr<cv::Mat> probeFrame(const CaptureSpec& spec, double wavelength_nm, double exposure_s,
                                       std::stop_token cancel) = 0;

  // Simulated rigs only (FailedPrecondition otherwise).
  virtual Status loadScene(const SceneSetup& scene) = 0;
  virtual void holdSceneTime(bool hold) = 0;
  virtual std::optional<double> sceneTimeS() const = 0;
};

}  // namespace mvhsi::daemon::protocol
