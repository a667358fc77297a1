// SPDX-License-Identifier: Apache-2.0
// The capture sequence (paper §2.3): one DSLR shot through the mirror tube, then per wavelength tune the LCTF
// (lctf mode, broadband lamp on) or set the OL490 band (ol490 mode, filter out of the path), wait for it to
// settle, expose the CCD; then white-reference frames (white tile under the tube) and dark frames (all light
// off) when requested, or white/dark taken from an earlier reference capture. A step is finished when its
// frame is on disk (atomic TIFF) and the manifest is rewritten; CCD frames are written by a frame writer
// thread while the next band exposes, so a crash loses the running step and the frames still waiting to be
// written (at most 3, and the one being written).
//
// plan() validates a request without touching the capture store (errors are InvalidArgument, OutOfRange,
// FailedPrecondition, Unavailable, ResourceExhausted with what to fix); run() executes a plan and always
// leaves a manifest with a final state: complete, aborted (abort/SIGTERM) or failed (device error, disk
// full).
#pragma once

#include <spdlog/logger.h>

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "daemon/config/daemon_config.h"
#include "daemon/devices/rig_devices.h"
#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"

namespace mvhsi::daemon {

struct CaptureRequest {
  CaptureKind kind = CaptureKind::Subject;  // subject: DSLR + bands; reference: white and/or dark only
  std::vector<double> wavelengths_nm;       // empty: sequencer.wavelengths_nm
  std::vector<double> exposures_s;  // empty: sequencer.exposure_s; one value: all bands; else one per band
  std::vector<double> white_exposures_s;  // empty: exposure × sequencer.white_exposure_scale
  std::optional<SpectralMode> mode;       // empty: sequencer.mode
  std::string subject_id, session_id, notes;
  bool white = false, dark = false;  // take white-reference / dark frames in this capture
  std::string references_from;       // or use those of this earlier reference capture
  std::optional<bool> dslr_raw;      // empty: sequencer.dslr_raw
  bool multiview = true;             // subject captures: the DSLR's five-view shot first (false: cube only)
  std::string run_id, run_stage;     // the protocol run that asks for it (never set by a client request)
};

enum class StepKind { Dslr, Band, White, Dark };
std::string_view toString(StepKind kind);

struct CaptureStep {
  StepKind kind = StepKind::Band;
  int band = -1;  // index into the band list (-1 for the DSLR)
  double wavelength_nm = 0;
  double exposure_s = 0;
  std::string file;  // relative path in the capture directory
};

struct CapturePlan {
  std::string id;
  CaptureKind kind = CaptureKind::Subject;
  SpectralMode mode = SpectralMode::Lctf;
  std::vector<double> wavelengths_nm, exposures_s, white_exposures_s;
  double fwhm_nm = 0;  // passband used: LCTF FWHM or OL490 band width
  bool dslr_raw = false;
  CaptureRequest request;
  std::vector<CaptureStep> steps;
  uint64_t estimated_bytes = 0;
  std::optional<Manifest> reference;  // the referenced capture's manifest
};

struct ProgressEvent {
  enum class Type { Started, StepStarted, StepFinished, Retrying, OperatorPrompt, Finished };
  Type type = Type::Started;
  std::string capture_id;
  int step = 0;  // index of the step this event is about (0-based)
  int total_steps = 0;
  StepKind step_kind = StepKind::Band;
  double wavelength_nm = 0;
  double exposure_s = 0;
  std::string message;
  std::optional<FileEntry> file;                  // StepFinished: the file written
  uint64_t prompt_id = 0;                         // OperatorPrompt: what `mvhsictl ack` acknowledges
  OperatorAction prompt_action;                   // OperatorPrompt: what the operator is asked to do
  CaptureState state = CaptureState::InProgress;  // Finished: final state
  std::string error;                              // Finished: why
  Clock::WallTime time;
};

using ProgressCallback = std::function<void(const ProgressEvent&)>;

// Stops a running capture: abort() cancels the running step (its partial data is dropped); stopAfterStep()
// lets the running step finish and stops before the next one (SIGTERM). Either ends the capture "aborted".
class CaptureControl {
 public:
  void abort(const std::string& reason);
  void stopAfterStep(const std::string& reason);
  std::stop_token token() const { return abort_.get_token(); }
  bool stopRequested() const { return stop_.load() || abort_.stop_requested(); }
  std::string reason() const;

 private:
  std::stop_source abort_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::string reason_;
};

struct StoredStill;  // still_collector.h
struct FrameRecord;

struct CaptureResult {
  std::string id;
  CaptureState state = CaptureState::Failed;  // Complete, Aborted or Failed
  std::string error;
  Manifest manifest;
};

class Sequencer {
 public:
  Sequencer(RigDevices devices, CaptureStore& store, Catalogue* catalogue, SequencerConfig config,
            uint64_t reserve_bytes, Clock& clock, std::shared_ptr<spdlog::logger> logger);

  StatusOr<CapturePlan> plan(const CaptureRequest& request);
  // Called with every frame right after it was taken (before it is written): the live preview shows them.
  using FrameObserver =
      std::function<void(const std::string& capture_id, const CaptureStep& step, const cv::Mat& image)>;
  void setFrameObserver(FrameObserver observer) { frame_observer_ = std::move(observer); }
  // Runs `plan`; the capture directory exists once the Started event was sent.
  CaptureResult run(const CapturePlan& plan, CaptureControl& control, const ProgressCallback& progress);

 private:
  struct Run;
  // plan(), capture_plan.cpp.
  Status planDevices(CapturePlan& p, bool white) const;
  Status planBands(const CaptureRequest& request, CapturePlan& p) const;
  Status openDevices(const CapturePlan& p) const;
  uint64_t estimateBytes(const CapturePlan& p) const;
  std::vector<drivers::Device*> usedDevices(const CapturePlan& p) const;
  Status reopen(drivers::Device* d) const;
  // run(), sequencer.cpp.
  Manifest startManifest(const CapturePlan& plan) const;
  Status begin(Run& r);
  Status runSteps(Run& r);
  CaptureResult finish(Run& r, CaptureState state, const std::string& error);
  void emit(Run& r, ProgressEvent event);
  void restore(Run& r) noexcept;
  // The steps, capture_steps.cpp.
  Status runStep(Run& r, size_t index);
  Status runDslrStep(Run& r, size_t index);
  Status runCcdStep(Run& r, size_t index);
  void recordFrame(Run& r, const CaptureStep& step, const FrameRecord& record);
  Status frameWritten(Run& r, size_t index, const FrameRecord& record, StatusOr<FileEntry> entry);
  Status exposeStill(Run& r, size_t index);
  StatusOr<StoredStill> storeStill(const std::string& id, const CaptureStep& step);
  Status collectStill(Run& r, bool reshoot);
  Status stepFinished(Run& r, size_t index);
  Status runStepsInOrder(Run& r);
  StatusOr<drivers::Frame> acquireFrame(Run& r, size_t index);
  drivers::TriggerMode ccdTriggerMode() const;
  StatusOr<drivers::Frame> shootCcd(Run& r, size_t index);
  StatusOr<drivers::Frame> freeRunningFrame(Run& r, size_t index, std::chrono::nanoseconds timeout);
  Status awaitExposureEnd(Run& r, Clock::TimePoint start, double exposure_s,
                          std::chrono::nanoseconds timeout);
  template <typename F>
  auto withRetries(Run& r, const CaptureStep& step, F&& attempt) -> decltype(attempt());
  // The light path, capture_optics.cpp.
  Status prepareOptics(Run& r);
  Status setUpLights(Run& r);
  Status lightsOff(Run& r);
  Status command(Run& r, double nm);
  Status tune(Run& r, double nm);
  void prepareNext(Run& r, size_t next);
  Status prepareCcdStep(Run& r, const CaptureStep& step);
  Status prepareDslrStep(Run& r, const CaptureStep& step);
  Status uncapLens(Run& r, const CaptureStep& step);
  Status recover(Run& r);
  Status askOperator(Run& r, const CaptureStep& step, const OperatorAction& action, const std::string& text);
  Status placeTarget(Run& r, const CaptureStep& step, drivers::Target target);
  std::chrono::nanoseconds settleTimeout() const;
  std::chrono::nanoseconds lightTimeout(const drivers::LightSource& light) const;

  RigDevices devices_;
  CaptureStore& store_;
  Catalogue* catalogue_;
  SequencerConfig config_;
  uint64_t reserve_bytes_;
  Clock& clock_;
  std::shared_ptr<spdlog::logger> log_;
  FrameObserver frame_observer_;
  // On a rig where people, not devices, place the tile and the cap: what the last capture left at the rig
  // (the tile under the tube, the lens capped), so that the next one asks for it to be undone before it
  // takes a frame that must see the subject. Captures run one at a time, on the capture thread.
  struct LeftAtRig {
    drivers::Target target = drivers::Target::Scene;
    bool lens_capped = false;
  } left_at_rig_;
};

}  // namespace mvhsi::daemon
