// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/daemon_server.h"

#include <google/protobuf/descriptor.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/resource_quota.h>

#include "daemon/auth/audit_interceptor.h"
#include "daemon/auth/auth_processor.h"
#include "daemon/auth/server_security.h"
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
        clock_(parts.clock),
        limits_(info_.server.max_streams, info_.server.max_streams_per_client),
        gate_(limits_, identifier_),
        devices_svc_(parts.devices, parts.controller, gate_),
        captures_svc_(parts.controller, query_, gate_),
        daemon_svc_(reporter_, broadcaster_, gate_),
        preview_svc_(parts.preview, info_.preview, gate_),
        scenes_svc_(parts.devices, parts.controller),
        protocols_svc_(parts.runner, gate_) {}

  Status secure(grpc::ServerBuilder& builder);
  void bound(grpc::ServerBuilder& builder) const;
  Status checkRoleTable() const;

  const ServerInfo info_;
  std::shared_ptr<spdlog::logger> log_;
  CaptureQuery query_;
  StatusReporter reporter_;
  StatusBroadcaster broadcaster_;
  Clock& clock_;
  // Declared before the services and the server: they outlive every call.
  ServerSecurity security_;
  Identifier identifier_{nullptr, false};
  std::unique_ptr<AuditLog> audit_;
  std::shared_ptr<AuthProcessor> processor_;
  StreamLimits limits_;
  StreamGate gate_;
  DevicesService devices_svc_;
  CapturesService captures_svc_;
  DaemonService daemon_svc_;
  PreviewService preview_svc_;
  ScenesService scenes_svc_;
  grpc::ResourceQuota quota_{"mvhsid"};
  ProtocolsService protocols_svc_;
  std::unique_ptr<grpc::Server> server_;
  std::atomic<bool> serving_{false};  // read by the watchdog thread
};

namespace {

// Every mvhsi.v1 service this server registers; each of their methods must be in the role table.
constexpr std::array kServices = {v1::Devices::service_full_name(), v1::Captures::service_full_name(),
                                  v1::Daemon::service_full_name(),  v1::Preview::service_full_name(),
                                  v1::Scenes::service_full_name(),  v1::Protocols::service_full_name()};

int milliseconds(double s) { return static_cast<int>(std::min(s * 1000.0, 2e9)); }

}  // namespace

Status DaemonServer::Impl::checkRoleTable() const {
  for (const char* name : kServices) {
    const auto* svc = google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(name);
    if (!svc) return absl::InternalError(fmt::format("service {} has no descriptor", name));
    for (int i = 0; i < svc->method_count(); ++i) {
      const std::string path = "/" + svc->full_name() + "/" + svc->method(i)->name();
      if (!findRpcRule(path))
        return absl::InternalError(fmt::format(
            "{} is not in the role table (daemon/auth/rpc_roles.cpp): every RPC needs its required role",
            path));
    }
  }
  return OkStatus();
}

// TLS and the auth processor, the audit log and its interceptor, the listening port.
Status DaemonServer::Impl::secure(grpc::ServerBuilder& builder) {
  MVHSI_ASSIGN_OR_RETURN(security_, loadServerSecurity(info_.listen, info_.server));
  identifier_ = Identifier(security_.tokens.get(), security_.client_certificates);
  if (!info_.server.audit_log.empty()) {
    MVHSI_ASSIGN_OR_RETURN(audit_, AuditLog::open(info_.server.audit_log, clock_, log_));
  }
  if (security_.authenticates()) {
    processor_ = std::make_shared<AuthProcessor>(identifier_, audit_.get());
    security_.credentials->SetAuthMetadataProcessor(processor_);
  }
  if (audit_) {
    std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> creators;
    creators.push_back(std::make_unique<AuditInterceptorFactory>(*audit_, identifier_));
    builder.experimental().SetInterceptorCreators(std::move(creators));
  }
  return OkStatus();
}

// What one connection and all of them together may hold.
void DaemonServer::Impl::bound(grpc::ServerBuilder& builder) const {
  const ServerConfig& c = info_.server;
  // Dead peers of long streams are found by pings and their slots freed; idle connections are closed.
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, milliseconds(c.keepalive_s));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, milliseconds(c.keepalive_timeout_s));
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS, milliseconds(c.idle_timeout_s));
  builder.AddChannelArgument(GRPC_ARG_SERVER_HANDSHAKE_TIMEOUT_MS, milliseconds(c.handshake_timeout_s));
  // Calls in flight on one connection: the client's streams and room for its unary calls.
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, c.max_streams_per_client + 32);
  builder.SetMaxSendMessageSize(8 << 20);
}

DaemonServer::DaemonServer(ServerParts parts, ServerInfo info, std::shared_ptr<spdlog::logger> logger)
    : impl_(std::make_unique<Impl>(parts, std::move(info), std::move(logger))) {}

DaemonServer::~DaemonServer() { shutdown(std::chrono::milliseconds(500)); }

Status DaemonServer::start() {
  MVHSI_RETURN_IF_ERROR(impl_->checkRoleTable());
  MVHSI_RETURN_IF_ERROR(ensureDescriptors(impl_->info_.server));
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  MVHSI_RETURN_IF_ERROR(impl_->secure(builder));
  builder.AddListeningPort(impl_->info_.listen, impl_->security_.credentials, &port_);
  impl_->bound(builder);
  impl_->quota_.Resize(size_t(impl_->info_.server.memory_mb) << 20);
  builder.SetResourceQuota(impl_->quota_);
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
  for (const char* svc : kServices) health->SetServingStatus(svc, true);
  impl_->serving_.store(true);
  impl_->log_->info("access: {}; streams at most {} ({} per client)", impl_->security_.describe(),
                    impl_->info_.server.max_streams, impl_->info_.server.max_streams_per_client);
  if (impl_->audit_)
    impl_->log_->info("audit log {}: {} lines, chain head {}", impl_->audit_->path().string(),
                      impl_->audit_->records(), impl_->audit_->head());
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
  if (impl_->audit_) {
    impl_->audit_->note("stopped");
    // The head, kept in the journal, is what catches lines cut off the end of the log later.
    impl_->log_->info("audit log {}: {} lines, chain head {}", impl_->audit_->path().string(),
                      impl_->audit_->records(), impl_->audit_->head());
  }
}

// Not serving (before start, during shutdown): nothing for the watchdog to worry about.
double DaemonServer::heartbeatAgeS() const {
  return impl_ && impl_->serving_.load() ? impl_->broadcaster_.heartbeatAgeS() : 0.0;
}

int DaemonServer::streamsOpenBy(const std::string& client) const {
  return impl_ ? impl_->limits_.openBy(client) : 0;
}

}  // namespace mvhsi::daemon
