// SPDX-License-Identifier: Apache-2.0
#include "daemon/auth/audit_interceptor.h"

#include <google/protobuf/message.h>
#include <google/protobuf/util/json_util.h>

namespace mvhsi::daemon {

namespace {

using grpc::experimental::InterceptionHookPoints;
using ojson = nlohmann::ordered_json;

constexpr size_t kMaxString = 256;

void cutLongStrings(ojson& j) {
  if (j.is_string()) {
    auto& s = j.get_ref<std::string&>();
    if (s.size() > kMaxString) {
      size_t cut = kMaxString;
      while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;  // whole UTF-8 characters
      s = s.substr(0, cut) + "…";
    }
  } else if (j.is_structured()) {
    for (auto& v : j) cutLongStrings(v);
  }
}

class AuditInterceptor final : public grpc::experimental::Interceptor {
 public:
  AuditInterceptor(grpc::experimental::ServerRpcInfo* info, AuditLog& audit, const Identifier& identifier)
      : info_(info), audit_(audit), identifier_(identifier), rule_(findRpcRule(info->method())) {
    record_.rpc = std::string(shortMethod(info->method()));
  }
  ~AuditInterceptor() override {
    // A call that ended without a status of its own (the client went away first).
    if (audited() && !finished_) finish("CANCELLED", "the call ended without a status (client went away)");
  }

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_INITIAL_METADATA)) {
      auto* ctx = info_->server_context();
      record_.peer = ctx->peer();
      const Identity who = identifier_.of(*ctx);
      record_.principal = who.principal;
      record_.certificate = who.certificate;
    }
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_MESSAGE) && audited() &&
        methods->GetRecvMessage()) {
      // Generated messages derive from Message alone, so the request's address is the Message's.
      record_.request =
          keyFieldsJson(*static_cast<const google::protobuf::Message*>(methods->GetRecvMessage()), *rule_);
      if (info_->type() == grpc::experimental::ServerRpcInfo::Type::SERVER_STREAMING) {
        record_.phase = "received";
        record_.outcome = "OK";
        audit_.record(record_);
      }
    }
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      const grpc::Status st = methods->GetSendStatus();
      if (audited() || isRefusal(st.error_code())) finish(codeName(st.error_code()), st.error_message());
    }
    methods->Proceed();
  }

 private:
  bool audited() const { return rule_ && rule_->audited; }
  void finish(const std::string& outcome, const std::string& message) {
    finished_ = true;
    record_.phase = "finished";
    record_.outcome = outcome;
    record_.message = message;
    audit_.record(record_);
  }

  grpc::experimental::ServerRpcInfo* info_;
  AuditLog& audit_;
  const Identifier& identifier_;
  const RpcRule* rule_;
  AuditRecord record_;
  bool finished_ = false;
};

}  // namespace

ojson keyFieldsJson(const google::protobuf::Message& request, const RpcRule& rule) {
  // A copy without the fields that are not key fields (notes, for one, are free text).
  std::unique_ptr<google::protobuf::Message> keys(request.New());
  keys->CopyFrom(request);
  const auto* refl = keys->GetReflection();
  std::vector<const google::protobuf::FieldDescriptor*> set;
  refl->ListFields(*keys, &set);
  const auto wanted = keyFields(rule);
  for (const auto* f : set)
    if (std::find(wanted.begin(), wanted.end(), f->name()) == wanted.end()) refl->ClearField(keys.get(), f);
  std::string text;
  google::protobuf::util::JsonPrintOptions opts;
  opts.preserve_proto_field_names = true;
  if (!google::protobuf::util::MessageToJsonString(*keys, &text, opts).ok()) return ojson::object();
  ojson j = ojson::parse(text, nullptr, false);
  if (j.is_discarded()) return ojson::object();
  cutLongStrings(j);
  return j;
}

bool isRefusal(grpc::StatusCode code) {
  return code == grpc::StatusCode::UNAUTHENTICATED || code == grpc::StatusCode::PERMISSION_DENIED ||
         code == grpc::StatusCode::RESOURCE_EXHAUSTED;
}

grpc::experimental::Interceptor* AuditInterceptorFactory::CreateServerInterceptor(
    grpc::experimental::ServerRpcInfo* info) {
  const RpcRule* rule = findRpcRule(info->method());
  if (rule && !rule->role) return nullptr;  // open RPCs (health) are never refused nor audited
  return new AuditInterceptor(info, audit_, identifier_);
}

}  // namespace mvhsi::daemon
