// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/protocols_service.h"

#include <algorithm>

#include "core/base/sha256.h"
#include "daemon/controller/request_checks.h"
#include "daemon/protocol/protocol_library.h"
#include "daemon/server/run_conversions.h"
#include "daemon/server/run_stream.h"
#include "daemon/server/streams.h"
#include "daemon/server/unary.h"

namespace mvhsi::daemon {

using grpc::CallbackServerContext;
namespace proto = protocol;

namespace {

std::string who(CallbackServerContext* ctx, const std::string& given) {
  return given.empty() ? ctx->peer() : given;
}

inline constexpr TextLimit kProtocolLimit{1 << 20, true};  // a protocol file's text

// Every field of a StartRun request, before anything is parsed or stored.
Status checkStart(const v1::StartRunRequest& r) {
  MVHSI_RETURN_IF_ERROR(checkText("protocol", r.protocol(), kIdLimit));
  MVHSI_RETURN_IF_ERROR(checkText("content", r.content(), kProtocolLimit));
  MVHSI_RETURN_IF_ERROR(checkText("file_name", r.file_name(), kIdLimit));
  MVHSI_RETURN_IF_ERROR(checkText("subject_id", r.subject_id(), kIdLimit));
  MVHSI_RETURN_IF_ERROR(checkText("session_id", r.session_id(), kIdLimit));
  MVHSI_RETURN_IF_ERROR(checkText("operator", r.operator_(), kIdLimit));
  MVHSI_RETURN_IF_ERROR(checkText("notes", r.notes(), kNotesLimit));
  MVHSI_RETURN_IF_ERROR(checkOptionalCaptureId("references_from", r.references_from()));
  if (r.protocol().empty() == r.content().empty())
    return absl::InvalidArgumentError(
        "give either a shipped protocol's name or a protocol file's content, not both");
  if (r.subject_id().empty())
    return absl::InvalidArgumentError("subject_id: a run needs a (pseudonymous) subject id");
  return OkStatus();
}

// A run id field: empty (the active run) or a run id; the reason and operator as free text of their limits.
Status checkRunRequest(const std::string& run_id, const std::string& reason, const std::string& op) {
  if (!run_id.empty()) MVHSI_RETURN_IF_ERROR(checkCaptureId("run_id", run_id));
  MVHSI_RETURN_IF_ERROR(checkText("reason", reason, kReasonLimit));
  return checkText("operator", op, kIdLimit);
}

}  // namespace

Status ProtocolsService::describe(const std::string& run_id, bool with_files, v1::RunInfo* out) const {
  const std::string id = run_id.empty() ? runner_.activeRunId() : run_id;
  if (id.empty()) return absl::FailedPreconditionError("no protocol run is active (mvhsictl protocol list)");
  MVHSI_ASSIGN_OR_RETURN(auto docs, runner_.store().read(id));
  toProto(proto::summarize(id, docs), out);
  if (auto live = runner_.status(id)) toProto(*live, out);
  out->set_directory(runner_.store().runDir(id).string());
  if (with_files) {
    for (const std::string& rel : runner_.store().files(id)) {
      const auto path = runner_.store().runDir(id) / rel;
      auto sha = sha256File(path);
      if (!sha.ok()) continue;  // vanished meanwhile
      std::error_code ec;
      auto* f = out->add_files();
      f->set_path(rel);
      f->set_sha256(*sha);
      f->set_bytes(std::filesystem::file_size(path, ec));
      f->set_role(rel.rfind("documents/", 0) == 0 ? "document"
                  : rel == "protocol.yaml"        ? "protocol"
                                                  : "report");
    }
  }
  return OkStatus();
}

grpc::ServerUnaryReactor* ProtocolsService::ListProtocols(CallbackServerContext* ctx,
                                                          const v1::ListProtocolsRequest*,
                                                          v1::ListProtocolsResponse* resp) {
  auto all = proto::shippedProtocols();
  if (all.ok())
    for (const auto& p : *all) toProto(p, resp->add_protocols(), true);
  return finishUnary(ctx, all.status());
}

grpc::ServerUnaryReactor* ProtocolsService::ValidateProtocol(CallbackServerContext* ctx,
                                                             const v1::ValidateProtocolRequest* req,
                                                             v1::ProtocolInfo* resp) {
  auto p =
      proto::parseProtocol(req->content(), req->file_name().empty() ? "protocol.yaml" : req->file_name());
  if (p.ok()) toProto(*p, resp, false);
  return finishUnary(ctx, p.status());
}

grpc::ServerUnaryReactor* ProtocolsService::StartRun(CallbackServerContext* ctx,
                                                     const v1::StartRunRequest* req, v1::RunResponse* resp) {
  if (Status st = checkStart(*req); !st.ok()) return finishUnary(ctx, st);
  auto p = req->protocol().empty()
               ? proto::parseProtocol(req->content(),
                                      req->file_name().empty() ? "protocol.yaml" : req->file_name())
               : proto::shippedProtocol(req->protocol());
  if (!p.ok()) return finishUnary(ctx, p.status());
  proto::StartRequest start;
  start.protocol = std::move(*p);
  start.subject_id = req->subject_id();
  start.session_id = req->session_id();
  start.operator_name = who(ctx, req->operator_());
  start.notes = req->notes();
  start.ack_all = req->ack_all();
  start.references_from = req->references_from();
  auto id = runner_.start(std::move(start));
  if (!id.ok()) return finishUnary(ctx, id.status());
  return finishUnary(ctx, describe(*id, false, resp->mutable_run()));
}

grpc::ServerUnaryReactor* ProtocolsService::PauseRun(CallbackServerContext* ctx, const v1::RunRequest* req,
                                                     v1::RunResponse* resp) {
  Status st = checkRunRequest(req->run_id(), req->reason(), req->operator_());
  if (st.ok()) st = runner_.pause(req->run_id(), req->reason(), who(ctx, req->operator_()));
  if (st.ok()) st = describe(req->run_id(), false, resp->mutable_run());
  return finishUnary(ctx, st);
}

grpc::ServerUnaryReactor* ProtocolsService::ResumeRun(CallbackServerContext* ctx, const v1::RunRequest* req,
                                                      v1::RunResponse* resp) {
  Status st = checkRunRequest(req->run_id(), req->reason(), req->operator_());
  if (st.ok()) st = runner_.resume(req->run_id(), who(ctx, req->operator_()));
  if (st.ok()) st = describe(req->run_id(), false, resp->mutable_run());
  return finishUnary(ctx, st);
}

grpc::ServerUnaryReactor* ProtocolsService::StopRun(CallbackServerContext* ctx, const v1::RunRequest* req,
                                                    v1::RunResponse* resp) {
  Status st = checkRunRequest(req->run_id(), req->reason(), req->operator_());
  if (st.ok()) st = runner_.stop(req->run_id(), req->reason(), who(ctx, req->operator_()));
  if (st.ok()) st = describe(req->run_id(), false, resp->mutable_run());
  return finishUnary(ctx, st);
}

grpc::ServerUnaryReactor* ProtocolsService::AbortRun(CallbackServerContext* ctx, const v1::RunRequest* req,
                                                     v1::RunResponse* resp) {
  Status st = checkRunRequest(req->run_id(), req->reason(), req->operator_());
  if (st.ok()) st = runner_.abort(req->run_id(), req->reason(), who(ctx, req->operator_()));
  if (st.ok()) st = describe(req->run_id(), false, resp->mutable_run());
  return finishUnary(ctx, st);
}

grpc::ServerUnaryReactor* ProtocolsService::AckPrompt(CallbackServerContext* ctx,
                                                      const v1::AckPromptRequest* req,
                                                      v1::RunResponse* resp) {
  Status st = checkRunRequest(req->run_id(), "", req->operator_());
  if (st.ok()) st = runner_.acknowledge(req->run_id(), req->prompt_seq(), who(ctx, req->operator_()));
  if (st.ok()) st = describe(req->run_id(), false, resp->mutable_run());
  return finishUnary(ctx, st);
}

grpc::ServerWriteReactor<v1::RunDocument>* ProtocolsService::WatchRun(CallbackServerContext* ctx,
                                                                      const v1::WatchRunRequest* req) {
  auto slot = gate_.admit(*ctx);
  if (!slot.ok()) return new RejectedStream<v1::RunDocument>(toGrpc(slot.status()));
  auto* stream = new RunDocumentStream(runner_);
  stream->holdSlot(std::move(*slot));
  const std::string id = req->run_id().empty() ? runner_.activeRunId() : req->run_id();
  if (id.empty()) {
    stream->reject(grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                                "no protocol run is active: name one (mvhsictl protocol list)"));
    return stream;
  }
  uint64_t token = 0;
  if (runner_.subscribe(id, req->from_seq(), stream->callback(), &token)) {
    stream->attach(token);
    return stream;
  }
  auto docs = runner_.store().read(id);
  if (!docs.ok())
    stream->reject(toGrpc(docs.status()));
  else
    stream->replay(*docs, req->from_seq());
  return stream;
}

grpc::ServerUnaryReactor* ProtocolsService::GetRun(CallbackServerContext* ctx, const v1::GetRunRequest* req,
                                                   v1::RunInfo* resp) {
  return finishUnary(ctx, describe(req->run_id(), req->with_files(), resp));
}

grpc::ServerUnaryReactor* ProtocolsService::ListRuns(CallbackServerContext* ctx,
                                                     const v1::ListRunsRequest* req,
                                                     v1::ListRunsResponse* resp) {
  std::vector<std::string> ids = runner_.store().list();
  std::reverse(ids.begin(), ids.end());  // newest first
  for (const std::string& id : ids) {
    v1::RunInfo info;
    if (!describe(id, false, &info).ok()) continue;  // a damaged run is listed by GetRun with its error
    if (!req->subject_id().empty() && info.subject_id() != req->subject_id()) continue;
    if (!req->session_id().empty() && info.session_id() != req->session_id()) continue;
    if (!req->protocol().empty() && info.protocol() != req->protocol()) continue;
    *resp->add_runs() = std::move(info);
    if (req->limit() > 0 && resp->runs_size() >= req->limit()) break;
  }
  return finishUnary(ctx, OkStatus());
}

grpc::ServerWriteReactor<v1::FileChunk>* ProtocolsService::DownloadRunFile(
    CallbackServerContext* ctx, const v1::DownloadRunFileRequest* req) {
  auto slot = gate_.admit(*ctx);
  if (!slot.ok()) return new RejectedStream<v1::FileChunk>(toGrpc(slot.status()));
  if (!proto::isValidRunId(req->run_id()))
    return new RejectedStream<v1::FileChunk>(
        grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "'" + req->run_id() + "' is not a run id"));
  const auto files = runner_.store().files(req->run_id());
  if (std::find(files.begin(), files.end(), req->path()) == files.end())
    return new RejectedStream<v1::FileChunk>(
        grpc::Status(grpc::StatusCode::NOT_FOUND,
                     fmt::format("run {} has no file '{}' (mvhsictl protocol show {} --files)", req->run_id(),
                                 req->path(), req->run_id())));
  const auto path = runner_.store().runDir(req->run_id()) / req->path();
  auto sha = sha256File(path);
  if (!sha.ok()) return new RejectedStream<v1::FileChunk>(toGrpc(sha.status()));
  auto* stream = new FileStream(path, req->offset(), *sha);
  stream->holdSlot(std::move(*slot));
  return stream;
}

}  // namespace mvhsi::daemon
