// SPDX-License-Identifier: Apache-2.0
#include "tests/fuzz/grpc/fuzz_daemon.h"

#include <spdlog/sinks/null_sink.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <thread>

#include "drivers/rig/rig.h"
#include "tests/fuzz/fuzz_support.h"

namespace mvhsi::fuzz {
namespace {

constexpr const char* kRigYaml = R"(
rig: {name: fuzz-rig}
simulation: {renderer: synthetic, seed: 7}
devices:
  dslr: {backend: sim, width: 429, height: 285}
  ccd: {backend: sim, width: 168, height: 128}
  lctf: {backend: sim}
  lamp: {backend: sim}
  ol490: {backend: sim}
  trigger: {backend: sim}
sequencer: {wavelengths_nm: [520, 560], exposure_s: 0.05}
storage: {reserve_mb: 1}
processing: {enabled: true, command: ["@FAKE@", "ok", "{capture_dir}", "{out_dir}"], timeout_s: 20}
)";

[[noreturn]] void harnessBroken(const char* what, const Status& status) {
  std::fprintf(stderr, "grpc_requests fuzz harness: %s: %s\n", what, status.ToString().c_str());
  std::abort();
}

}  // namespace

FuzzDaemon::FuzzDaemon() : dir_(scratchDir() / "daemon"), sentinel_(scratchDir() / "outside-the-data-root") {
  std::filesystem::create_directories(dir_);
  std::ofstream(sentinel_) << "a request must never reach this file\n";
  log_ = std::make_shared<spdlog::logger>("fuzz", std::make_shared<spdlog::sinks::null_sink_mt>());
  std::string yaml = kRigYaml;
  yaml.replace(yaml.find("@FAKE@"), 6, MVHSI_FAKE_PROCESSOR);
  auto root = drivers::parseYaml(yaml, "fuzz-rig.yaml");
  if (!root.ok()) harnessBroken("rig yaml", root.status());
  auto config = daemon::parseDaemonConfig(*root, "fuzz-rig.yaml");
  if (!config.ok()) harnessBroken("daemon config", config.status());
  config_ = *config;
  drivers::RigOptions o;
  o.clock = &clock_;
  o.force_zero_latency = true;
  for (const auto& s : daemon::daemonSections()) o.other_top_level_keys.insert(s);
  auto rig = drivers::buildRig(*root, "fuzz-rig.yaml", ".", o);
  if (!rig.ok()) harnessBroken("rig", rig.status());
  devices_ = std::make_unique<daemon::DeviceManager>(std::move(*rig), clock_);
  if (Status st = devices_->openAll(); !st.ok()) harnessBroken("devices", st);
  store_ = std::make_unique<daemon::CaptureStore>(dir_ / "data");
  if (Status st = store_->init(); !st.ok()) harnessBroken("store", st);
  auto catalogue = daemon::Catalogue::open(store_->cataloguePath());
  if (!catalogue.ok()) harnessBroken("catalogue", catalogue.status());
  catalogue_ = std::move(*catalogue);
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
