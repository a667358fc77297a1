// SPDX-License-Identifier: Apache-2.0
// Decorators that log every device call the sequencer makes, with the rig clock's time, then forward to the
// simulated device. Tests assert the order of calls and the timing between them.
#pragma once

#include <functional>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "core/base/clock.h"
#include "drivers/common/white_target.h"
#include "drivers/frame_camera/frame_camera.h"
#include "drivers/light_source/light_source.h"
#include "drivers/still_camera/still_camera.h"
#include "drivers/tunable_filter/tunable_filter.h"

namespace mvhsi::daemon::testing {

struct Call {
  double start_ms;   // rig clock at the call
  double end_ms;     // rig clock when it returned
  std::string what;  // "lctf.setWavelength(520)"
};

class CallLog {
 public:
  explicit CallLog(const Clock& clock) : clock_(clock), t0_(clock.now()) {}
  double nowMs() const { return std::chrono::duration<double, std::milli>(clock_.now() - t0_).count(); }
  template <typename F>
  auto record(const std::string& what, F&& f) {
    const double start = nowMs();
    auto result = f();
    std::lock_guard lock(mutex_);
    calls_.push_back({start, nowMs(), what});
    return result;
  }
  std::vector<Call> calls() const {
    std::lock_guard lock(mutex_);
    return calls_;
  }
  // Only the calls whose text starts with one of the prefixes.
  std::vector<std::string> names(const std::vector<std::string>& prefixes = {}) const {
    std::vector<std::string> out;
    for (const auto& c : calls()) {
      bool keep = prefixes.empty();
      for (const auto& p : prefixes) keep = keep || c.what.rfind(p, 0) == 0;
      if (keep) out.push_back(c.what);
    }
    return out;
  }
  std::function<void(const std::string&)> before;  // hook run before every call (e.g. abort mid-exposure)

 private:
  const Clock& clock_;
  Clock::TimePoint t0_;
  mutable std::mutex mutex_;
  std::vector<Call> calls_;
};

#define MVHSI_FORWARD_DEVICE(inner)                                                                   \
  drivers::DeviceInfo info() const override { return inner->info(); }                                 \
  drivers::DeviceState state() const override { return inner->state(); }                              \
  Status open() override { return inner->open(); }                                                    \
  void close() noexcept override { inner->close(); }                                                  \
  drivers::PropertySet& properties() override { return inner->properties(); }                         \
  const drivers::PropertySet& properties() const override { return inner->properties(); }             \
  void setStateObserver(drivers::StateObserver o) override { inner->setStateObserver(std::move(o)); } \
  drivers::TransportStatistics transportStatistics() const override { return inner->transportStatistics(); }

inline std::string num(double v) { return fmt::format("{:g}", v); }

template <typename F>
auto logged(CallLog& log, const std::string& what, F&& f) {
  if (log.before) log.before(what);
  return log.record(what, f);
}

class RecordingFilter final : public drivers::TunableFilter {
 public:
  RecordingFilter(drivers::TunableFilter* inner, CallLog& log) : d_(inner), log_(log) {}
  MVHSI_FORWARD_DEVICE(d_)
  drivers::FilterRange range() const override { return d_->range(); }
  Status setWavelength(double nm) override {
    return logged(log_, "lctf.setWavelength(" + num(nm) + ")", [&] { return d_->setWavelength(nm); });
  }
  StatusOr<double> wavelength() override { return d_->wavelength(); }
  StatusOr<bool> busy() override { return d_->busy(); }
  std::chrono::nanoseconds typicalSettle() const override { return d_->typicalSettle(); }
  Status waitSettled(std::chrono::nanoseconds t, std::stop_token c) override {
    return logged(log_, "lctf.waitSettled", [&] { return d_->waitSettled(t, c); });
  }
  drivers::Passband passband(double nm) const override { return d_->passband(nm); }
  bool hasSlide() const override { return d_->hasSlide(); }
  Status setInPath(bool in_path) override { return d_->setInPath(in_path); }
  bool inPath() const override { return d_->inPath(); }

 private:
  drivers::TunableFilter* d_;
  CallLog& log_;
};

class RecordingLight final : public drivers::LightSource {
 public:
  RecordingLight(drivers::LightSource* inner, std::string role, CallLog& log)
      : d_(inner), role_(std::move(role)), log_(log) {}
  MVHSI_FORWARD_DEVICE(d_)
  drivers::LightSourceRange range() const override { return d_->range(); }
  Status setBand(double c, double b, double i) override {
    return logged(log_, role_ + ".setBand(" + num(c) + "," + num(b) + ")",
                  [&] { return d_->setBand(c, b, i); });
  }
  Status setSpectrum(const drivers::Spectrum& s) override {
    return logged(log_, role_ + ".setSpectrum", [&] { return d_->setSpectrum(s); });
  }
  Status setOutput(bool on) override {
    return logged(log_, role_ + ".setOutput(" + (on ? "on" : "off") + ")", [&] { return d_->setOutput(on); });
  }
  StatusOr<bool> outputOn() override { return d_->outputOn(); }
  std::chrono::nanoseconds switchingTime() const override { return d_->switchingTime(); }
  Status waitSettled(std::chrono::nanoseconds t, std::stop_token c) override {
    return logged(log_, role_ + ".waitSettled", [&] { return d_->waitSettled(t, c); });
  }
  drivers::Spectrum emittedSpectrum() const override { return d_->emittedSpectrum(); }

 private:
  drivers::LightSource* d_;
  std::string role_;
  CallLog& log_;
};

class RecordingCamera final : public drivers::FrameCamera {
 public:
  RecordingCamera(drivers::FrameCamera* inner, CallLog& log) : d_(inner), log_(log) {}
  MVHSI_FORWARD_DEVICE(d_)
  cv::Size sensorSize() const override { return d_->sensorSize(); }
  drivers::FrameCameraCapabilities capabilities() const override {
    drivers::FrameCameraCapabilities c = d_->capabilities();
    c.exposure_end = c.exposure_end && !no_exposure_end && !free_run_only;
    if (free_run_only) c.trigger_modes = {drivers::TriggerMode::FreeRun};
    return c;
  }
  StatusOr<drivers::FrameSettings> configure(const drivers::FrameSettings& s) override {
    return logged(log_, "ccd.configure(" + num(s.exposure_s) + ")", [&] { return d_->configure(s); });
  }
  drivers::FrameSettings settings() const override { return d_->settings(); }
  Status startAcquisition(int n) override {
    first_of_acquisition_ = true;
    return logged(log_, "ccd.startAcquisition", [&] { return d_->startAcquisition(n); });
  }
  Status trigger() override {
    if (free_run_only) return absl::FailedPreconditionError("no software trigger: the camera free-runs");
    return logged(log_, "ccd.trigger", [&] { return d_->trigger(); });
  }
  Status waitExposureEnd(std::chrono::nanoseconds t, std::stop_token c) override {
    if (no_exposure_end) return FrameCamera::waitExposureEnd(t, c);  // Unimplemented
    return logged(log_, "ccd.waitExposureEnd", [&] { return d_->waitExposureEnd(t, c); });
  }
  StatusOr<drivers::Frame> waitFrame(std::chrono::nanoseconds t, std::stop_token c) override {
    auto f = logged(log_, "ccd.waitFrame", [&] { return d_->waitFrame(t, c); });
    if (f.ok() && free_run_only && std::exchange(first_of_acquisition_, false))
      f->timestamp -= std::chrono::seconds(1);  // a frame the driver had in flight: begun before the start
    if (f.ok()) frames_returned.push_back(f->pixels.clone());
    return f;
  }
  Status stopAcquisition() override {
    return logged(log_, "ccd.stopAcquisition", [&] { return d_->stopAcquisition(); });
  }
  // As a camera that cannot tell when its exposure ends (Aravis, V4L2).
  bool no_exposure_end = false;
  // As a camera without a software trigger (V4L2) whose stream hands out first, after every start, a frame
  // begun a second before it.
  bool free_run_only = false;
  std::vector<cv::Mat> frames_returned;  // every frame waitFrame() gave, in order

 private:
  drivers::FrameCamera* d_;
  CallLog& log_;
  bool first_of_acquisition_ = false;
};

class RecordingStill final : public drivers::StillCamera {
 public:
  RecordingStill(drivers::StillCamera* inner, CallLog& log) : d_(inner), log_(log) {}
  MVHSI_FORWARD_DEVICE(d_)
  cv::Size imageSize() const override { return d_->imageSize(); }
  StatusOr<drivers::StillSettings> configure(const drivers::StillSettings& s) override {
    return d_->configure(s);
  }
  drivers::StillSettings settings() const override { return d_->settings(); }
  Status expose(std::stop_token c) override {
    if (log_.before) log_.before("dslr.capture");
    return log_.record("dslr.capture", [&] { return d_->expose(c); });
  }
  StatusOr<drivers::StillImage> download() override { return d_->download(); }
  std::optional<Clock::TimePoint> pictureReadyAt() const override { return d_->pictureReadyAt(); }
  StatusOr<cv::Mat> liveViewFrame(int s) override { return d_->liveViewFrame(s); }

 private:
  drivers::StillCamera* d_;
  CallLog& log_;
};

class RecordingTarget final : public drivers::WhiteTarget {
 public:
  RecordingTarget(drivers::WhiteTarget* inner, CallLog& log) : d_(inner), log_(log) {}
  Status place(drivers::Target t, std::stop_token c) override {
    return log_.record(t == drivers::Target::WhiteReference ? "target(white)" : "target(scene)",
                       [&] { return d_->place(t, c); });
  }

 private:
  drivers::WhiteTarget* d_;
  CallLog& log_;
};

}  // namespace mvhsi::daemon::testing
