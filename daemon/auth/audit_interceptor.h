// SPDX-License-Identifier: Apache-2.0
// Writes the audit lines of the calls the auth processor let in: every call of an audited RPC (its key
// fields and outcome; a stream also when it is received) and every call refused by the daemon itself
// (RESOURCE_EXHAUSTED from the stream limits, PERMISSION_DENIED, UNAUTHENTICATED). The processor writes the
// lines of the calls it refuses.
#pragma once

#include <grpcpp/support/server_interceptor.h>

#include "daemon/auth/audit_log.h"
#include "daemon/auth/identity.h"
#include "daemon/auth/rpc_roles.h"

namespace google::protobuf {
class Message;
}

namespace mvhsi::daemon {

// The rule's key fields of `request`, as proto3 JSON with field names as in the .proto; long strings are cut
// to 256 bytes.
nlohmann::ordered_json keyFieldsJson(const google::protobuf::Message& request, const RpcRule& rule);

bool isRefusal(grpc::StatusCode code);

class AuditInterceptorFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  AuditInterceptorFactory(AuditLog& audit, const Identifier& identifier)
      : audit_(audit), identifier_(identifier) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override;

 private:
  AuditLog& audit_;
  const Identifier& identifier_;
};

}  // namespace mvhsi::daemon
