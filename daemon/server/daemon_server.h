// SPDX-License-Identifier: Apache-2.0
// The gRPC server of mvhsid: the mvhsi.v1 services (Devices, Captures, Daemon, Preview, Scenes, Protocols,
// one file each), the standard grpc.health.v1 health service and server reflection. Streams use the callback
// API. absl::Status codes map one to one onto gRPC codes; messages say what to fix. In front of the services:
// TLS and the auth processor (daemon/auth/), the audit interceptor, the stream limits, keepalive and idle
// timeouts and a resource quota (docs/security.md).
#pragma once

#include <grpcpp/grpcpp.h>
#include <spdlog/logger.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>

#include "core/base/clock.h"
#include "daemon/controller/capture_controller.h"
#include "daemon/devices/device_manager.h"
#include "daemon/preview/preview_hub.h"
#include "daemon/protocol/protocol_runner.h"
#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"

namespace mvhsi::daemon {

struct ServerInfo {
  std::string listen;  // as requested ("127.0.0.1:50051", port 0 = any free port)
  std::string config_file;
  PreviewConfig preview;
  ServerConfig server;  // TLS, tokens, audit log ("" = none), limits, timeouts; server.listen is not used
};

// What the services delegate to; everything outlives the server.
struct ServerParts {
  DeviceManager& devices;
  CaptureStore& store;
  Catalogue& catalogue;
  CaptureController& controller;
  PreviewHub& preview;
  Clock& clock;
  protocol::ProtocolRunner& runner;
};

class DaemonServer {
 public:
  DaemonServer(ServerParts parts, ServerInfo info, std::shared_ptr<spdlog::logger> logger);
  ~DaemonServer();

  // Loads the TLS files and tokens, opens the audit log, binds and starts serving. Unavailable with the
  // address when it cannot bind; the security checks' own errors otherwise.
  Status start();
  int port() const { return port_; }  // the bound port
  // Marks the health service NOT_SERVING, cancels streams and stops within `grace`.
  void shutdown(std::chrono::milliseconds grace);
  // Seconds since the status broadcaster last ran (the systemd watchdog checks it).
  double heartbeatAgeS() const;
  // Streams open now that count against `client` ("'viewer-1'", "host 127.0.0.1"): what the stream limits
  // see, so that tests can wait for a stream to be admitted instead of probing with another one.
  int streamsOpenBy(const std::string& client) const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
};

}  // namespace mvhsi::daemon
