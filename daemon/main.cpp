// SPDX-License-Identifier: Apache-2.0
// mvhsid: the acquisition daemon. `mvhsid --config FILE --listen ADDR --data DIR` (docs/daemon.md).
// Signals: SIGTERM/SIGINT finish the running capture step, record the capture as aborted and exit 0; a second
// one cuts the step short. SIGHUP is logged (restart to apply a changed config). systemd: Type=notify
// (READY/STOPPING/STATUS), WATCHDOG pings while the status loop runs, journald logging.
#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <thread>

#include "core/base/atomic_file.h"
#include "core/base/clock.h"
#include "daemon/auth/server_options.h"
#include "daemon/auth/server_security.h"
#include "daemon/auth/token_command.h"
#include "daemon/config/daemon_config.h"
#include "daemon/controller/capture_controller.h"
#include "daemon/devices/device_manager.h"
#include "daemon/preview/preview_hub.h"
#include "daemon/protocol/controller_run_rig.h"
#include "daemon/protocol/protocol_runner.h"
#include "daemon/server/daemon_server.h"
#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"
#include "daemon/storage/reconcile.h"
#include "drivers/rig/rig.h"
#include "mvhsi/version.h"

namespace fs = std::filesystem;
using namespace mvhsi;
using namespace mvhsi::daemon;

namespace {

// Under systemd (stderr connected to the journal) log to journald with priorities; else the console.
std::shared_ptr<spdlog::logger> makeLogger(const std::string& level) {
  std::shared_ptr<spdlog::logger> log;
  if (std::getenv("JOURNAL_STREAM") || std::getenv("INVOCATION_ID")) {
    log = std::make_shared<spdlog::logger>("mvhsid",
                                           std::make_shared<spdlog::sinks::systemd_sink_mt>("mvhsid"));
    log->set_pattern("%v");
  } else {
    log = std::make_shared<spdlog::logger>("mvhsid", std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
    log->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%l%$ %v");
  }
  log->set_level(spdlog::level::from_str(level));
  log->flush_on(spdlog::level::info);
  return log;
}

fs::path defaultConfig() {
  if (fs::exists("/etc/mvhsi/rig.yaml")) return "/etc/mvhsi/rig.yaml";
  for (const char* p : {MVHSI_INSTALLED_SIM_CONFIG, MVHSI_SOURCE_SIM_CONFIG})
    if (fs::exists(p)) return p;
  return "/etc/mvhsi/rig.yaml";
}

fs::path defaultData() {
  if (const char* d = std::getenv("STATE_DIRECTORY")) return d;  // systemd StateDirectory=
  return "/var/lib/mvhsi";
}

int fail(const std::shared_ptr<spdlog::logger>& log, const Status& st) {
  log->critical("{}", messageOf(st));
  sd_notifyf(0, "STATUS=failed: %s", messageOf(st).c_str());
  return 1;
}

// Watchdog: ping at half the interval while the status loop is alive (a deadlocked daemon stops pinging
// and systemd restarts it). Not running when systemd did not ask for it.
std::jthread startWatchdog(const DaemonServer& server) {
  uint64_t watchdog_usec = 0;
  if (sd_watchdog_enabled(0, &watchdog_usec) <= 0 || watchdog_usec == 0) return {};
  return std::jthread([&server, watchdog_usec](std::stop_token st) {
    const auto period = std::chrono::microseconds(watchdog_usec / 2);
    while (!st.stop_requested()) {
      if (server.heartbeatAgeS() < double(watchdog_usec) / 2e6) sd_notify(0, "WATCHDOG=1");
      std::mutex m;
      std::condition_variable_any cv;
      std::unique_lock lock(m);
      cv.wait_for(lock, st, period, [] { return false; });
    }
  });
}

// Until a stop signal's shutdown has finished: the first SIGTERM/SIGINT lets the running step finish, then
// stops the controller, the server and the preview; a second one cuts the step short. SIGHUP is logged.
void runSignalLoop(const sigset_t& signals, CaptureController& controller, protocol::ProtocolRunner& runner,
                   DaemonServer& server, PreviewHub& preview, spdlog::logger& log,
                   const std::string& config_name) {
  std::atomic<bool> done{false};
  std::jthread stopper;
  for (;;) {
    siginfo_t info{};
    timespec tick{0, 200 * 1000 * 1000};
    const int sig = sigtimedwait(&signals, &info, &tick);
    if (done.load()) break;
    if (sig < 0) continue;
    if (sig == SIGHUP) {
      log.warn("SIGHUP: configuration reload is not supported; restart mvhsid to apply a changed {}",
               config_name);
      continue;
    }
    if (stopper.joinable()) {
      log.warn("second stop signal: aborting the running step");
      controller.abortNow("aborted: daemon stopped (second signal)");
      continue;
    }
    const std::string name = sig == SIGTERM ? "SIGTERM" : "SIGINT";
    log.info("{}: finishing the running step, then stopping", name);
    sd_notify(0, "STOPPING=1\nSTATUS=stopping");
    // `sig` dies with this loop iteration while the thread runs on: the signal's name goes by value.
    stopper = std::jthread([&controller, &runner, &server, &preview, &done, name] {
      runner.shutdown("daemon stopping (" + name + ")");  // the run ends aborted after its running step
      controller.shutdown("daemon stopping (" + name + ")");
      server.shutdown(std::chrono::milliseconds(2000));
      preview.stop();
      done.store(true);
    });
  }
}

// Tests and demos run the simulated rig (devices, scene, protocol runs) on a faster clock.
std::unique_ptr<Clock> makeClock(double time_scale) {
  if (time_scale == 1) return std::make_unique<SteadyClock>();
  return std::make_unique<ScaledClock>(time_scale);
}

// A real device would be driven outside its timing: any refuses a scaled clock.
Status checkTimeScale(double time_scale, const drivers::Rig& rig, spdlog::logger& log) {
  if (time_scale == 1) return OkStatus();
  for (drivers::DeviceRole role : rig.roles())
    if (const auto& info = rig.device(role)->info(); info.backend != "sim")
      return absl::FailedPreconditionError(
          fmt::format("time scale {}: refused, {} is a real device ({} backend); a scaled clock is for "
                      "simulated rigs only (drop --time-scale / time.scale)",
                      time_scale, info.id, info.backend));
  log.warn("the daemon's clock runs {}x faster than real time (simulated rig)", time_scale);
  return OkStatus();
}

// Runs the daemon died in (kill -9, crash) are marked failed before anyone can ask about them.
Status recoverRuns(const protocol::RunStore& runs, Clock& clock, spdlog::logger& log) {
  MVHSI_RETURN_IF_ERROR(runs.init());
  auto interrupted = protocol::recoverInterruptedRuns(runs, clock);
  if (!interrupted.ok()) return annotate(interrupted.status(), "recovering protocol runs");
  for (const auto& id : *interrupted)
    log.warn("protocol run {} was interrupted by a daemon stop and is now failed", id);
  return OkStatus();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"mvhsid: the mvhsi acquisition daemon (gRPC API mvhsi.v1, docs/daemon.md)"};
  std::string config_path = defaultConfig().string();
  std::string listen = "127.0.0.1:50051";
  std::string data = defaultData().string();
  std::string log_level = "info";
  std::string port_file;
  std::string rig_calibration;
  bool zero_latency = false, no_processing = false;
  double time_scale = 1;
  app.set_version_flag("--version", std::string("mvhsid ") + kVersion + " (" + gitRevision() + ")");
  app.add_option("--config", config_path, "Rig + daemon config (YAML)")->capture_default_str();
  auto* listen_opt = app.add_option("--listen", listen, "host:port to serve on (port 0: any free port)")
                         ->capture_default_str();
  app.add_option("--data", data, "Data root: captures/ and catalogue.sqlite")->capture_default_str();
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error")->capture_default_str();
  app.add_option("--port-file", port_file, "Write the bound port here once serving (for scripts)");
  app.add_flag("--zero-latency", zero_latency, "Simulated devices never wait (tests, benchmarks)");
  app.add_flag("--no-processing", no_processing, "Do not run post-capture processing");
  auto* rig_opt = app.add_option("--rig", rig_calibration,
                                 "Rig calibration for the 3-D processing (overrides processing.rig)");
  ServerAccessOptions access;
  addServerAccessOptions(app, access);
  TokenCommand token_cmd;
  addTokenCommand(app, token_cmd);
  auto* scale_opt = app.add_option("--time-scale", time_scale,
                                   "Run the daemon's clock N times faster (simulated rigs only; overrides "
                                   "time.scale)")
                        ->check(CLI::Range(0.001, 10000.0));
  CLI11_PARSE(app, argc, argv);
  if (token_cmd.token->parsed()) return runTokenCommand(token_cmd);

  auto log = makeLogger(log_level);
  log->info("mvhsid {} ({}) starting: config {}, data {}", kVersion, gitRevision(), config_path, data);

  // Signals go to the signal loop below only: block them before any thread exists.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  std::string config_text;
  auto root = drivers::loadYamlFile(config_path, &config_text);
  if (!root.ok())
    return fail(
        log, annotate(root.status(), "pass --config FILE (the simulated rig: daemon/config/sim-rig.yaml)"));
  const std::string config_name = fs::path(config_path).filename().string();
  auto config = parseDaemonConfig(*root, config_name);
  if (!config.ok()) return fail(log, config.status());
  if (no_processing) config->processing.enabled = false;
  {
    // processing.rig is relative to the config file, --rig to the working directory.
    fs::path rig_path = rig_opt->count() ? fs::path(rig_calibration) : config->processing.rig;
    if (!rig_path.empty() && rig_path.is_relative())
      rig_path = fs::absolute(rig_opt->count() ? rig_path : fs::path(config_path).parent_path() / rig_path);
    if (Status st = applyProcessingRig(config->processing, rig_path.lexically_normal()); !st.ok())
      return fail(log, st);
    if (!rig_path.empty() && config->processing.enabled)
      log->info("processing uses the rig calibration {}", rig_path.string());
    else if (!rig_path.empty())
      log->info("processing is off: the rig calibration {} is not used", rig_path.string());
  }
  if (!listen_opt->count() && !config->server.listen.empty()) listen = config->server.listen;
  applyServerAccessOptions(access, fs::path(config_path).parent_path(), fs::absolute(data), config->server);
  // Before any device is opened: an address that would be served unprotected stops mvhsid here.
  if (Status st = checkListenSecurity(listen, config->server); !st.ok()) return fail(log, st);
  if (!scale_opt->count()) time_scale = config->time_scale;

  const std::unique_ptr<Clock> clock_owner = makeClock(time_scale);
  Clock& clock = *clock_owner;
  // The operator at the rig, for the devices that need one (a manual lamp) and the captures (white tile, lens
  // cap); the controller routes the prompts into the capture's events, `mvhsictl ack` answers them.
  auto device_prompter = std::make_shared<DevicePrompter>(std::make_shared<OperatorPrompts>());
  drivers::RigOptions rig_options;
  rig_options.clock = &clock;
  rig_options.operator_prompter = device_prompter;
  rig_options.force_zero_latency = zero_latency;
  rig_options.config_text = config_text;
  for (const auto& s : daemonSections()) rig_options.other_top_level_keys.insert(s);
  auto rig = drivers::buildRig(*root, config_name, fs::path(config_path).parent_path(), rig_options);
  if (!rig.ok()) return fail(log, rig.status());
  log->info("rig '{}': {} ({})", (*rig)->name(), drivers::roleNames((*rig)->roles()),
            (*rig)->simulated() ? "simulated, renderer " + (*rig)->rendererName() : "hardware");
  if (Status st = checkTimeScale(time_scale, **rig, *log); !st.ok()) return fail(log, st);
  for (const std::string& notice : (*rig)->notices()) log->warn("{}", notice);

  CaptureStore store(fs::absolute(data).lexically_normal());
  if (Status st = store.init(); !st.ok()) return fail(log, st);
  auto catalogue = Catalogue::open(store.cataloguePath());
  if (!catalogue.ok()) return fail(log, catalogue.status());
  auto report = reconcile(store, **catalogue, formatUtc(clock.wallNow()));
  if (!report.ok()) return fail(log, annotate(report.status(), "reconciling the catalogue"));
  log->info(
      "catalogue: {} captures; {} interrupted capture(s) marked incomplete, {} temporaries removed, {} "
      "recovered file(s)",
      report->captures, report->interrupted.size(), report->temporaries_removed, report->recovered_files);
  for (const auto& id : report->interrupted)
    log->warn("capture {} was interrupted and is now incomplete", id);
  for (const auto& f : report->corrupt_files) log->error("damaged file after a crash: {}", f);
  for (const auto& u : report->unreadable) log->error("unreadable capture: {}", u);
  protocol::RunStore runs(store.root());
  if (Status st = recoverRuns(runs, clock, *log); !st.ok()) return fail(log, st);

  DeviceManager devices(std::move(*rig), clock);
  PreviewHub preview(devices, config->preview, clock, log);
  CaptureController controller(devices, store, **catalogue, *config, clock, log, &preview, device_prompter);
  // In the background: a device that initialises for a minute must not hold back READY=1. Each change is
  // logged and published (the controller subscribed above).
  devices.start();
  protocol::ControllerRunRig run_rig(controller, devices, store, config->sequencer,
                                     protocol::calibrationId(config->processing.rig));
  protocol::ProtocolRunner runner(
      run_rig, runs, clock,
      protocol::RunnerOptions{
          .time_scale = time_scale, .software_version = kVersion, .software_git = gitRevision()},
      log);
  DaemonServer server(ServerParts{devices, store, **catalogue, controller, preview, clock, runner},
                      ServerInfo{listen, fs::absolute(config_path).string(), config->preview, config->server},
                      log);
  if (Status st = server.start(); !st.ok()) return fail(log, st);
  log->info("serving mvhsi.v1 on {}:{} (health, reflection on)", listen.substr(0, listen.rfind(':')),
            server.port());
  if (!port_file.empty()) {
    if (Status st = writeFileAtomic(port_file, std::to_string(server.port()) + "\n"); !st.ok())
      return fail(log, st);
  }
  sd_notifyf(0, "READY=1\nSTATUS=serving on port %d\nMAINPID=%lu", server.port(), (unsigned long)getpid());

  std::jthread watchdog = startWatchdog(server);
  runSignalLoop(signals, controller, runner, server, preview, *log, config_name);
  watchdog.request_stop();
  log->info("mvhsid stopped");
  return 0;
}
