// SPDX-License-Identifier: Apache-2.0
// The gate in front of every handler: gRPC runs it on each call's metadata before the call reaches a
// service. It names the caller (identity.h), looks the RPC up in the role table (rpc_roles.h) and refuses
// with UNAUTHENTICATED (no or unknown credentials) or PERMISSION_DENIED (role too low, RPC not in the table),
// writing each refusal to the audit log. A refused call never reaches a handler, so it touches no device and
// no file (beyond its audit line).
#pragma once

#include <grpcpp/security/auth_metadata_processor.h>

#include "daemon/auth/audit_log.h"
#include "daemon/auth/identity.h"

namespace mvhsi::daemon {

// The decision without gRPC's plumbing: OK, or the refusal.
Status authorize(const Identity& who, std::string_view method);

class AuthProcessor final : public grpc::AuthMetadataProcessor {
 public:
  // `audit` may be null (no audit trail).
  AuthProcessor(const Identifier& identifier, AuditLog* audit) : identifier_(identifier), audit_(audit) {}

  // A lookup may re-read the tokens file: run it off gRPC's transport threads.
  bool IsBlocking() const override { return true; }
  grpc::Status Process(const InputMetadata& auth_metadata, grpc::AuthContext* context,
                       OutputMetadata* consumed_auth_metadata, OutputMetadata* response_metadata) override;

 private:
  const Identifier& identifier_;
  AuditLog* audit_;
};

}  // namespace mvhsi::daemon
