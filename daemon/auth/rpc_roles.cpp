// SPDX-License-Identifier: Apache-2.0
#include "daemon/auth/rpc_roles.h"

#include <array>

namespace mvhsi::daemon {

namespace {

constexpr auto V = Role::Viewer, O = Role::Operator, A = Role::Admin;

// viewer: status, devices, captures, downloads, watching; operator: captures, aborts, preview, protocol runs,
// prompts; admin: properties, scenes, deletes, configuration. Reflection follows the viewer role.
constexpr std::array kRules = {
    RpcRule{"/grpc.health.v1.Health/Check", std::nullopt, false, ""},
    RpcRule{"/grpc.health.v1.Health/Watch", std::nullopt, false, ""},
    RpcRule{"/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", V, false, ""},
    RpcRule{"/grpc.reflection.v1.ServerReflection/ServerReflectionInfo", V, false, ""},

    RpcRule{"/mvhsi.v1.Daemon/GetStatus", V, false, ""},
    RpcRule{"/mvhsi.v1.Daemon/WatchStatus", V, false, ""},

    RpcRule{"/mvhsi.v1.Devices/ListDevices", V, false, ""},
    RpcRule{"/mvhsi.v1.Devices/GetDevice", V, false, ""},
    RpcRule{"/mvhsi.v1.Devices/SetProperty", A, true, "role,name,value,text"},
    RpcRule{"/mvhsi.v1.Devices/WatchDevices", V, false, ""},

    RpcRule{"/mvhsi.v1.Captures/StartCapture", O, true,
            "kind,mode,wavelengths_nm,exposures_s,subject_id,session_id,references_from,white,dark"},
    RpcRule{"/mvhsi.v1.Captures/WatchCapture", V, false, ""},
    RpcRule{"/mvhsi.v1.Captures/AbortCapture", O, true, "id,reason"},
    RpcRule{"/mvhsi.v1.Captures/GetCapture", V, false, ""},
    RpcRule{"/mvhsi.v1.Captures/ListCaptures", V, false, ""},
    RpcRule{"/mvhsi.v1.Captures/DeleteCapture", A, true, "id,force"},
    RpcRule{"/mvhsi.v1.Captures/DownloadFile", V, false, ""},
    RpcRule{"/mvhsi.v1.Captures/ProcessCapture", O, true, "id"},
    RpcRule{"/mvhsi.v1.Captures/CancelProcessing", O, true, "id,reason"},
    RpcRule{"/mvhsi.v1.Captures/AcknowledgePrompt", O, true, "capture_id,prompt_id"},

    RpcRule{"/mvhsi.v1.Preview/StreamPreview", O, true, "source,fps,max_frames"},

    RpcRule{"/mvhsi.v1.Scenes/ListScenes", V, false, ""},
    RpcRule{"/mvhsi.v1.Scenes/LoadScene", A, true, "scene,params"},

    RpcRule{"/mvhsi.v1.Protocols/ListProtocols", V, false, ""},
    RpcRule{"/mvhsi.v1.Protocols/ValidateProtocol", V, false, ""},
    RpcRule{"/mvhsi.v1.Protocols/StartRun", O, true,
            "protocol,file_name,subject_id,session_id,operator,ack_all"},
    RpcRule{"/mvhsi.v1.Protocols/PauseRun", O, true, "run_id,reason,operator"},
    RpcRule{"/mvhsi.v1.Protocols/ResumeRun", O, true, "run_id,reason,operator"},
    RpcRule{"/mvhsi.v1.Protocols/StopRun", O, true, "run_id,reason,operator"},
    RpcRule{"/mvhsi.v1.Protocols/AbortRun", O, true, "run_id,reason,operator"},
    RpcRule{"/mvhsi.v1.Protocols/AckPrompt", O, true, "run_id,prompt_seq,operator"},
    RpcRule{"/mvhsi.v1.Protocols/WatchRun", V, false, ""},
    RpcRule{"/mvhsi.v1.Protocols/GetRun", V, false, ""},
    RpcRule{"/mvhsi.v1.Protocols/ListRuns", V, false, ""},
    RpcRule{"/mvhsi.v1.Protocols/DownloadRunFile", V, false, ""},
};

}  // namespace

std::string_view toString(Role role) {
  switch (role) {
    case Role::Viewer:
      return "viewer";
    case Role::Operator:
      return "operator";
    case Role::Admin:
      return "admin";
  }
  return "?";
}

StatusOr<Role> parseRole(std::string_view text) {
  for (Role r : {Role::Viewer, Role::Operator, Role::Admin})
    if (text == toString(r)) return r;
  return absl::InvalidArgumentError(fmt::format("unknown role '{}' (use viewer, operator or admin)", text));
}

std::span<const RpcRule> rpcRules() { return kRules; }

const RpcRule* findRpcRule(std::string_view method) {
  for (const auto& r : kRules)
    if (r.method == method) return &r;
  return nullptr;
}

std::vector<std::string> keyFields(const RpcRule& rule) {
  std::vector<std::string> out;
  std::string_view s = rule.key_fields;
  while (!s.empty()) {
    const size_t comma = s.find(',');
    out.emplace_back(s.substr(0, comma));
    s = comma == std::string_view::npos ? std::string_view{} : s.substr(comma + 1);
  }
  return out;
}

std::string_view shortMethod(std::string_view method) {
  if (!method.empty() && method[0] == '/') method.remove_prefix(1);
  const size_t slash = method.find('/');
  const size_t dot = method.rfind('.', slash);
  return dot == std::string_view::npos || slash == std::string_view::npos ? method : method.substr(dot + 1);
}

}  // namespace mvhsi::daemon
