// SPDX-License-Identifier: Apache-2.0
// A whole mvhsid without its process, for the gRPC request fuzz target: the simulated rig (zero latency,
// small frames), storage, catalogue, capture controller, preview, protocol runner and the gRPC server on a
// loopback port, in a temporary directory. Processing runs the processing runner's test stand-in
// (tests/daemon/processing/fake_processor.sh: a few lines of shell), not the real pipeline.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "core/base/clock.h"
#include "daemon/config/daemon_config.h"
#include "daemon/controller/capture_controller.h"
#include "daemon/devices/device_manager.h"
#include "daemon/preview/preview_hub.h"
#include "daemon/protocol/controller_run_rig.h"
#include "daemon/protocol/protocol_runner.h"
#include "daemon/protocol/run_documents.h"
#include "daemon/server/daemon_server.h"
#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"

namespace mvhsi::fuzz {

class FuzzDaemon {
 public:
  // Aborts the process when the daemon cannot start: the harness, not the code under test, is broken then.
  FuzzDaemon();
  ~FuzzDaemon();
  FuzzDaemon(const FuzzDaemon&) = delete;
  FuzzDaemon& operator=(const FuzzDaemon&) = delete;

  int port() const { return server_->port(); }
  // Ends whatever a request left running (a protocol run holds the rig for minutes of real time), so that
  // the next input meets an idle daemon.
  void settle();
  // A file beside (not inside) the data root: a request that reaches outside the root may remove it.
  const std::filesystem::path& sentinel() const { return sentinel_; }

 private:
  std::filesystem::path dir_, sentinel_;
  SteadyClock clock_;
  std::shared_ptr<spdlog::logger> log_;
  daemon::DaemonConfig config_;
  std::unique_ptr<daemon::DeviceManager> devices_;
  std::unique_ptr<daemon::CaptureStore> store_;
  std::unique_ptr<daemon::Catalogue> catalogue_;
  std::unique_ptr<daemon::PreviewHub> preview_;
  std::unique_ptr<daemon::CaptureController> controller_;
  std::unique_ptr<daemon::protocol::RunStore> runs_;
  std::unique_ptr<daemon::protocol::ControllerRunRig> run_rig_;
  std::unique_ptr<daemon::protocol::ProtocolRunner> runner_;
  std::unique_ptr<daemon::DaemonServer> server_;
};

}  // namespace mvhsi::fuzz
