// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/daemon_server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include "daemon/controller/capture_query.h"
#include "daemon/controller/daemon_status.h"
#include "daemon/server/captures_service.h"
#include "daemon/server/conversions.h"
#include "daemon/server/daemon_service.h"
#include "daemon/server/devices_service.h"
#include "daemon/server/preview_service.h"
#include "daemon/server/protocols_service.h"
#include "daemon/server/scenes_service.h"
#include "daemon/server/streams.h"

namespace mvhsi::daemon {

class DaemonServer::Impl {
 public:
  Impl(ServerParts parts, ServerInfo info, std::shared_ptr<spdlog::logger> logger)
      : info_(std::move(info)),
        log_(std::move(logger)),
        query_(parts.store, parts.catalogue),
        reporter_(parts.devices, parts.store, parts.controller, parts.clock, info_.config_file),
        broadcaster_([this] { return toProto(reporter_.report()); }),
        devices_svc_(parts.devices, parts.controller),
        captures_svc_(parts.controller, query_),
        daemon_svc_(reporter_, broadcaster_),
        preview_svc_(parts.preview, info_.preview),
        scenes_svc_(parts.devices, parts.controller),
        protocols_svc_(parts.runner) {}

  const ServerInfo info_;
  std::shared_ptr<spdlog::logger> log_;
  CaptureQuery query_;
  StatusReporter reporter_;
  StatusBroadcaster broadcaster_;
  DevicesService devices_svc_;
  CapturesService captures_svc_;
  DaemonService daemon_svc_;
  PreviewService preview_svc_;
  ScenesService scenes_svc_;
  ProtocolsService protocols_svc_;
  std::unique_ptr<grpc::Server> server_;
  std::atomic<bool> serving_{false};  // read by the watchdog thread
};

DaemonServer::DaemonServer(ServerParts parts, ServerInfo info, std::shared_ptr<spdlog::logger> logger)
    : impl_(std::make_unique<Impl>(parts, std::move(info), std::move(logger))) {}

DaemonServer::~DaemonServer() { shutdown(std::chrono::milliseconds(500)); }

Status DaemonServer::start() {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(impl_->info_.listen, grpc::InsecureServerCredentials(), &port_);
  builder.RegisterService(&impl_->devices_svc_);
  builder.RegisterService(&impl_->captures_svc_);
  builder.RegisterService(&impl_->daemon_svc_);
  builder.RegisterService(&impl_->preview_svc_);
  builder.RegisterService(&impl_->scenes_svc_);
  builder.RegisterService(&impl_->protocols_svc_);
  builder.SetMaxSendMessageSize(8 << 20);
  impl_->server_ = builder.BuildAndStart();
  if (!impl_->server_ || port_ == 0)
    return absl::UnavailableError(fmt::format(
        "cannot listen on {} (address in use, or not a valid host:port?); choose another with --listen",
        impl_->info_.listen));
  const std::string host = impl_->info_.listen.substr(0, impl_->info_.listen.rfind(':'));
  impl_->reporter_.setListen(fmt::format("{}:{}", host, port_));
  auto* health = impl_->server_->GetHealthCheckService();
  health->SetServingStatus("", true);
  for (const char* svc : {"mvhsi.v1.Devices", "mvhsi.v1.Captures", "mvhsi.v1.Daemon", "mvhsi.v1.Preview",
                          "mvhsi.v1.Scenes", "mvhsi.v1.Protocols"})
    health->SetServingStatus(svc, true);
  impl_->serving_.store(true);
  return OkStatus();
}

void DaemonServer::shutdown(std::chrono::milliseconds grace) {
  if (!impl_ || !impl_->server_) return;
  impl_->serving_.store(false);
  impl_->server_->GetHealthCheckService()->SetServingStatus(false);
  impl_->broadcaster_.stop();  // ends WatchStatus streams
  impl_->server_->Shutdown(std::chrono::system_clock::now() + grace);
  impl_->server_->Wait();
  impl_->server_.reset();
}

// Not serving (before start, during shutdown): nothing for the watchdog to worry about.
double DaemonServer::heartbeatAgeS() const {
  return impl_ && impl_->serving_.load() ? impl_->broadcaster_.heartbeatAgeS() : 0.0;
}

}  // namespace mvhsi::daemon
