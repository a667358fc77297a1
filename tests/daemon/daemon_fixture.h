// SPDX-License-Identifier: Apache-2.0
// A daemon without its process: the simulated rig (zero latency, small frames), storage, catalogue and
// capture controller in a temporary data root, with helpers that run a capture to its end and collect its
// events. The controller and server tests build on it.
#pragma once

#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>

#include <chrono>
#include <condition_variable>
#include <latch>
#include <mutex>
#include <vector>

#include "core/base/clock.h"
#include "daemon/config/daemon_config.h"
#include "daemon/controller/capture_controller.h"
#include "daemon/devices/device_manager.h"
#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"
#include "tests/daemon/support/sim_daemon_core.h"
#include "tests/daemon/temp_dir.h"

namespace mvhsi::daemon::testing {

// Events of one stream, as a gRPC stream would queue them (the callback runs under the hub's lock).
class EventLog {
 public:
  EventHub::Callback callback() {
    return [this](const DaemonEvent& e) {
      std::lock_guard lock(mutex_);
      events_.push_back(e);
      cv_.notify_all();
    };
  }
  // Waits (at most a minute: a hung capture fails the test, it does not hang it) for an event of `type`.
  bool waitFor(DaemonEvent::Type type) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::seconds(60), [&] {
      for (const auto& e : events_)
        if (e.type == type) return true;
      return false;
    });
  }
  std::vector<DaemonEvent> events() const {
    std::lock_guard lock(mutex_);
    return events_;
  }
  int count(DaemonEvent::Type type) const {
    int n = 0;
    for (const auto& e : events()) n += e.type == type;
    return n;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<DaemonEvent> events_;
};

class DaemonFixture : public TempDirTest {
 protected:
  static std::string fakeProcessor() {
    return std::string(MVHSI_TEST_SOURCE_DIR) + "/tests/daemon/processing/fake_processor.sh";
  }
  // `processing`: "" (off) or a fake_processor.sh mode (ok, fail, …).
  void SetUp() override { SetUpDaemon(""); }
  void SetUpDaemon(const std::string& processing) {
    TempDirTest::SetUp();
    const std::string yaml = simRigYaml({.processing_mode = processing, .fake_processor = fakeProcessor()});
    auto core = makeSimDaemonCore(yaml, "unit-rig.yaml", dir_ / "data", clock_);
    ASSERT_TRUE(core.ok()) << core.status();
    config_ = std::move(core->config);
    devices_ = std::move(core->devices);
    store_ = std::move(core->store);
    catalogue_ = std::move(core->catalogue);
    log_ = std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>());
    makeController();
  }
  void TearDown() override {
    controller_.reset();
    devices_.reset();
    TempDirTest::TearDown();
  }
  // A new controller on the same rig and data root (the daemon restarted: no event history).
  void makeController() {
    controller_.reset();
    controller_ = std::make_unique<CaptureController>(*devices_, *store_, *catalogue_, config_, clock_, log_);
  }

  static CaptureRequest request(std::vector<double> nm = {520, 560}) {
    CaptureRequest r;
    r.wavelengths_nm = std::move(nm);
    return r;
  }
  // Runs a capture (and its processing, if it follows) to its end; its id, or "" when it was refused.
  std::string capture(const CaptureRequest& r, EventLog& log, bool skip_processing = true) {
    uint64_t token = 0;
    auto id = controller_->start(r, skip_processing, log.callback(), &token);
    EXPECT_TRUE(id.ok()) << id.status();
    if (!id.ok()) return "";
    EXPECT_TRUE(log.waitFor(DaemonEvent::Type::CaptureFinished));
    const auto events = log.events();
    for (const auto& e : events) {
      if (e.type == DaemonEvent::Type::CaptureFinished && e.processing_follows) {
        EXPECT_TRUE(log.waitFor(DaemonEvent::Type::ProcessingFinished));
      }
    }
    controller_->events().unsubscribe(token);
    return *id;
  }
  std::string capture(const CaptureRequest& r, bool skip_processing = true) {
    EventLog log;
    return capture(r, log, skip_processing);
  }
  // A capture aborted (reason "test") as its first band starts: that step's StepStarted event is held (on the
  // capture thread) until the abort is in, so the sequencer stops there whatever the timing.
  std::string abortedCapture(const CaptureRequest& r) {
    std::latch reached(1), aborted(1);
    bool first = true;
    EventLog log;
    auto forward = log.callback();
    uint64_t token = 0;
    auto id = controller_->start(
        r, true,
        [&](const DaemonEvent& e) {
          forward(e);
          if (e.type == DaemonEvent::Type::StepStarted && e.step_kind != "dslr" &&
              std::exchange(first, false)) {
            reached.count_down();
            aborted.wait();
          }
        },
        &token);
    EXPECT_TRUE(id.ok()) << id.status();
    if (!id.ok()) return "";
    reached.wait();
    EXPECT_TRUE(controller_->abort(*id, "test").ok());
    aborted.count_down();
    EXPECT_TRUE(log.waitFor(DaemonEvent::Type::CaptureFinished));
    controller_->events().unsubscribe(token);
    EXPECT_EQ(log.events().back().state, "aborted");
    EXPECT_EQ(log.events().back().code, absl::StatusCode::kAborted);
    return *id;
  }

  SteadyClock clock_;
  DaemonConfig config_;
  std::shared_ptr<spdlog::logger> log_;
  std::unique_ptr<DeviceManager> devices_;
  std::unique_ptr<CaptureStore> store_;
  std::unique_ptr<Catalogue> catalogue_;
  std::unique_ptr<CaptureController> controller_;
};

}  // namespace mvhsi::daemon::testing
