// SPDX-License-Identifier: Apache-2.0
#include "tests/fuzz/grpc/fuzz_daemon.h"

#include <spdlog/sinks/null_sink.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <thread>

#include "tests/daemon/support/sim_daemon_core.h"
#include "tests/fuzz/fuzz_support.h"

namespace mvhsi::fuzz {
namespace {

[[noreturn]] void harnessBroken(const char* what, const Status& status) {
  std::fprintf(stderr, "grpc_requests fuzz harness: %s: %s\n", what, status.ToString().c_str());
  std::abort();
}

}  // namespace

FuzzDaemon::FuzzDaemon() : dir_(scratchDir() / "daemon"), sentinel_(scratchDir() / "outside-the-data-root") {
  std::filesystem::create_directories(dir_);
  std::ofstream(sentinel_) << "a request must never reach this file\n";
  log_ = std::make_shared<spdlog::logger>("fuzz", std::make_shared<spdlog::sinks::null_sink_mt>());
  const std::string yaml = daemon::testing::simRigYaml({.name = "fuzz-rig",
                                                        .ccd_width = 168,
                                                        .ccd_height = 128,
                                                        .processing_mode = "ok",
                                                        .fake_processor = MVHSI_FAKE_PROCESSOR});
  auto core = daemon::testing::makeSimDaemonCore(yaml, "fuzz-rig.yaml", dir_ / "data", clock_);
  if (!core.ok()) harnessBroken("daemon", core.status());
  config_ = std::move(core->config);
  devices_ = std::move(core->devices);
  store_ = std::move(core->store);
  catalogue_ = std::move(core->catalogue);
  preview_ = std::make_unique<daemon::PreviewHub>(*devices_, config_.preview, clock_, log_);
  controller_ = std::make_unique<daemon::CaptureController>(*devices_, *store_, *catalogue_, config_, clock_,
                                                            log_, preview_.get());
  runs_ = std::make_unique<daemon::protocol::RunStore>(store_->root());
  if (Status st = runs_->init(); !st.ok()) harnessBroken("run store", st);
  run_rig_ = std::make_unique<daemon::protocol::ControllerRunRig>(*controller_, *devices_, *store_,
                                                                  config_.sequencer, "");
  runner_ = std::make_unique<daemon::protocol::ProtocolRunner>(*run_rig_, *runs_, clock_,
                                                               daemon::protocol::RunnerOptions{}, log_);
  server_ = std::make_unique<daemon::DaemonServer>(
      daemon::ServerParts{*devices_, *store_, *catalogue_, *controller_, *preview_, clock_, *runner_},
      daemon::ServerInfo{"127.0.0.1:0", "fuzz-rig.yaml", config_.preview, daemon::ServerConfig{}}, log_);
  if (Status st = server_->start(); !st.ok()) harnessBroken("server", st);
}

FuzzDaemon::~FuzzDaemon() {
  server_.reset();
  runner_.reset();
  run_rig_.reset();
  controller_.reset();
  preview_.reset();
}

void FuzzDaemon::settle() {
  if (!runner_->activeRunId().empty()) (void)runner_->abort("", "fuzz input done", "fuzz");
  // A run ends within its running capture (zero latency here): a few seconds at most.
  for (int i = 0; i < 500 && !runner_->activeRunId().empty(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const auto status = controller_->status();
  if (!status.capture_id.empty()) (void)controller_->abort(status.capture_id, "fuzz input done");
}

}  // namespace mvhsi::fuzz
