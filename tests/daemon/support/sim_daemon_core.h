// SPDX-License-Identifier: Apache-2.0
// What a daemon is made of below its server, without its process: the simulated rig at zero latency with
// small frames, its devices opened, the capture store and the catalogue in a data root. The controller and
// server tests (tests/daemon/daemon_fixture.h) and the gRPC request fuzz target (tests/fuzz/grpc) build on
// it, each adding the parts above it that it needs.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "core/base/clock.h"
#include "core/base/status.h"
#include "daemon/config/daemon_config.h"
#include "daemon/devices/device_manager.h"
#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"

namespace mvhsi::daemon::testing {

struct SimRigYaml {
  std::string name = "unit-rig";
  int ccd_width = 336, ccd_height = 256;
  // A mode of tests/daemon/processing/fake_processor.sh (ok, fail, …) run as the processing command, or ""
  // for processing off.
  std::string processing_mode;
  std::filesystem::path fake_processor;
};
// The rig config: both cameras simulated by the synthetic renderer (seed 7), two bands at 50 ms.
std::string simRigYaml(const SimRigYaml& rig);

struct SimDaemonCore {
  DaemonConfig config;
  std::unique_ptr<DeviceManager> devices;
  std::unique_ptr<CaptureStore> store;
  std::unique_ptr<Catalogue> catalogue;
};
// `yaml` parsed as the config `name`, its rig built on `clock` (which must outlive the result) and opened,
// the store initialised in `data_root`. The first failure, with what failed.
StatusOr<SimDaemonCore> makeSimDaemonCore(const std::string& yaml, const std::string& name,
                                          const std::filesystem::path& data_root, Clock& clock);

}  // namespace mvhsi::daemon::testing
