// SPDX-License-Identifier: Apache-2.0
#include "daemon/auth/auth_processor.h"

namespace mvhsi::daemon {

namespace {

std::optional<std::string_view> find(const grpc::AuthMetadataProcessor::InputMetadata& md,
                                     std::string_view key) {
  auto it = md.find(grpc::string_ref(key.data(), key.size()));
  if (it == md.end()) return std::nullopt;
  return std::string_view(it->second.data(), it->second.size());
}

}  // namespace

Status authorize(const Identity& who, std::string_view method) {
  const RpcRule* rule = findRpcRule(method);
  if (!rule)
    return absl::PermissionDeniedError(
        fmt::format("'{}' is not in mvhsid's role table, so nobody may call it", method));
  if (!rule->role || !who.role) return OkStatus();
  if (!grants(*who.role, *rule->role))
    return absl::PermissionDeniedError(fmt::format("'{}' has the role {}; {} needs {} (docs/security.md)",
                                                   who.principal, toString(*who.role), shortMethod(method),
                                                   toString(*rule->role)));
  return OkStatus();
}

grpc::Status AuthProcessor::Process(const InputMetadata& auth_metadata, grpc::AuthContext* context,
                                    OutputMetadata* consumed_auth_metadata, OutputMetadata*) {
  const std::string method(find(auth_metadata, ":path").value_or(""));
  const RpcRule* rule = findRpcRule(method);
  if (rule && !rule->role) return grpc::Status::OK;  // health checks stay open
  Identity who;
  Status st;
  if (auto id = identifier_.identify(*context, find(auth_metadata, "authorization")); id.ok()) {
    who = *id;
    st = authorize(who, method);
  } else {
    who.certificate = certificateSubject(*context);
    st = id.status();
  }
  (void)consumed_auth_metadata;  // the token stays visible to the audit interceptor, which names the caller
  if (st.ok()) return grpc::Status::OK;
  AuditRecord r;
  r.principal = who.principal;
  r.certificate = who.certificate;
  // gRPC does not give the processor the peer's address (docs/security.md, "Audit trail").
  r.rpc = method.empty() ? "(no :path)" : std::string(shortMethod(method));
  r.phase = "refused";
  r.outcome = codeName(static_cast<int>(st.code()));
  r.message = messageOf(st);
  if (audit_) audit_->record(r);
  return grpc::Status(static_cast<grpc::StatusCode>(st.code()), messageOf(st));
}

}  // namespace mvhsi::daemon
