// SPDX-License-Identifier: Apache-2.0
// A RunRig for the runner's tests: every capture takes `capture_s` on a VirtualClock (so cadence and pauses
// are exact), probes return what the test sets, and a hook lets a test act while a given capture runs (a
// pause or a stop asked mid-capture, a light switched on before the next safe point).
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>
#include <thread>

#include "core/base/clock.h"
#include "daemon/protocol/protocol_runner.h"
#include "daemon/protocol/run_rig.h"

namespace mvhsi::daemon::protocol::testing {

struct TakenCapture {
  CaptureRequest request;
  double at_s = 0;  // virtual time since the clock's start
};

class FakeRunRig final : public RunRig {
 public:
  explicit FakeRunRig(VirtualClock& clock) : clock_(clock) {}

  // Called while capture `n` (1-based, across the run) runs, after its time has passed.
  std::function<void(int n, const CaptureRequest&)> on_capture;
  double capture_s = 2;
  double probe_s = 0;  // each suspender probe frame (dark or motion) takes this long
  bool all_simulated = true;
  bool processing = false;  // captures report processing queued, results delivered at once
  // With processing: what capture n's processing ends as (default: complete); a result of state "" is never
  // delivered (the processing is still pending when the run ends).
  std::function<ProcessingResult(int n, const std::string& id)> processed_as;
  std::atomic<double> dark_dn{0};   // what darkLevel() reads
  std::atomic<int> lost_checks{0};  // lostDevices() reports the CCD lost for this many more calls
  std::atomic<double> shift_px{0};  // the subject's image shift in probeFrame()

  RigIdentity identity() const override {
    RigIdentity id;
    id.name = "fake-rig";
    id.simulated = true;
    id.all_simulated = all_simulated;
    id.renderer = "fake";
    return id;
  }
  Status claim(const std::string& run_id, const std::string& description) override {
    std::lock_guard lock(mutex_);
    if (!holder_.empty()) return absl::FailedPreconditionError(holder_description_ + " holds the rig");
    holder_ = run_id;
    holder_description_ = description;
    return OkStatus();
  }
  void release(const std::string& run_id) override {
    std::lock_guard lock(mutex_);
    if (holder_ == run_id) holder_.clear();
  }
  std::string holder() const {
    std::lock_guard lock(mutex_);
    return holder_;
  }

  StatusOr<CaptureOutcome> capture(const CaptureRequest& request, const Stop& stop,
                                   std::function<void(const ProcessingResult&)> processed) override {
    int n = 0;
    {
      std::lock_guard lock(mutex_);
      taken_.push_back({request, seconds(clock_.elapsed())});
      n = int(taken_.size());
    }
    advance(capture_s);
    if (on_capture) on_capture(n, request);
    CaptureOutcome o;
    o.capture_id = fmt::format("20260101T000000Z-{:06x}", n);
    o.state = stop.abort.stop_requested() ? "aborted" : "complete";
    o.processing_queued = processing && o.state == "complete";
    if (o.processing_queued && processed) {
      ProcessingResult r{o.capture_id, "complete", "", nlohmann::json::object()};
      r.results["oximetry"] = {{"mean_sto2", 0.5 + 0.01 * n}, {"mean_thb_uM_cm", 40.0}};
      if (processed_as) r = processed_as(n, o.capture_id);
      if (!r.state.empty()) processed(r);  // before capture() returns: kept until the event is written
    }
    return o;
  }
  void cancelProcessing(const std::vector<std::string>& ids, const std::string&) override {
    std::lock_guard lock(mutex_);
    cancelled_.insert(cancelled_.end(), ids.begin(), ids.end());
  }
  std::vector<LostDevice> lostDevices(const CaptureSpec&) override {
    if (lost_checks.load() <= 0) return {};
    --lost_checks;
    return {{"ccd", "ccd is lost and does not reopen (unplugged)"}};
  }
  StatusOr<double> darkLevel(double, std::stop_token) override {
    advance(probe_s);
    ++dark_probes_;
    return dark_dn.load();
  }
  StatusOr<cv::Mat> probeFrame(const CaptureSpec&, double, double, std::stop_token) override {
    advance(probe_s);
    // A smooth blob (phase correlation needs texture) that moves right by shift_px.
    cv::Mat m(64, 64, CV_64F);
    const double cx = 28 + shift_px.load();
    for (int y = 0; y < m.rows; ++y)
      for (int x = 0; x < m.cols; ++x)
        m.at<double>(y, x) = 1000 * std::exp(-((x - cx) * (x - cx) + (y - 30.0) * (y - 30.0)) / 40.0);
    return m;
  }
  Status loadScene(const SceneSetup& scene) override {
    std::lock_guard lock(mutex_);
    scenes_.push_back(scene.scene);
    return OkStatus();
  }
  void holdSceneTime(bool hold) override { scene_held_ = hold; }
  std::optional<double> sceneTimeS() const override { return std::nullopt; }

  std::vector<TakenCapture> taken() const {
    std::lock_guard lock(mutex_);
    return taken_;
  }
  std::vector<std::string> cancelled() const {
    std::lock_guard lock(mutex_);
    return cancelled_;
  }
  std::vector<std::string> scenes() const {
    std::lock_guard lock(mutex_);
    return scenes_;
  }
  int darkProbes() const { return dark_probes_.load(); }
  bool sceneHeld() const { return scene_held_.load(); }

 private:
  static double seconds(Clock::Duration d) { return std::chrono::duration<double>(d).count(); }
  void advance(double s) {
    clock_.advance(std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double>(s)));
  }

  VirtualClock& clock_;
  mutable std::mutex mutex_;
  std::string holder_, holder_description_;
  std::vector<TakenCapture> taken_;
  std::vector<std::string> cancelled_, scenes_;  // cancelProcessing()'s captures, loadScene()'s scenes
  std::atomic<int> dark_probes_{0};
  std::atomic<bool> scene_held_{false};
};

// Polls `pred` (real time) until it holds or `timeout` passes.
template <typename Pred>
bool eventually(Pred pred, std::chrono::milliseconds timeout = std::chrono::milliseconds(10000)) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

}  // namespace mvhsi::daemon::protocol::testing
