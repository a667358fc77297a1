// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/captures_service.h"

#include "daemon/server/conversions.h"
#include "daemon/server/streams.h"
#include "daemon/server/unary.h"

namespace mvhsi::daemon {

using grpc::CallbackServerContext;

grpc::ServerWriteReactor<v1::CaptureEvent>* CapturesService::StartCapture(
    CallbackServerContext*, const v1::StartCaptureRequest* req) {
  auto* stream = new EventStream(controller_.events(), req->wait_for_processing());
  uint64_t token = 0;
  auto id = controller_.start(fromProto(*req), req->skip_processing(), stream->callback(), &token);
  if (id.ok())
    stream->attach(token);
  else
    stream->reject(toGrpc(id.status()));
  return stream;
}

grpc::ServerWriteReactor<v1::CaptureEvent>* CapturesService::WatchCapture(
    CallbackServerContext*, const v1::WatchCaptureRequest* req) {
  auto* stream = new EventStream(controller_.events(), req->include_processing());
  uint64_t token = 0;
  auto final_event = controller_.watch(req->id(), stream->callback(), &token);
  if (!final_event.ok()) {
    stream->reject(toGrpc(final_event.status()));
  } else if (*final_event) {
    stream->finalOnly(**final_event);
  } else {
    stream->attach(token);
  }
  return stream;
}

grpc::ServerUnaryReactor* CapturesService::AbortCapture(CallbackServerContext* ctx,
                                                        const v1::AbortCaptureRequest* req,
                                                        v1::AbortCaptureResponse* resp) {
  auto id = controller_.abort(req->id(), req->reason());
  if (id.ok()) resp->set_capture_id(*id);
  return finishUnary(ctx, id.status());
}

grpc::ServerUnaryReactor* CapturesService::GetCapture(CallbackServerContext* ctx,
                                                      const v1::GetCaptureRequest* req, v1::Capture* resp) {
  auto c = query_.details(req->id());
  if (c.ok()) toProto(*c, resp);
  return finishUnary(ctx, c.status());
}

grpc::ServerUnaryReactor* CapturesService::ListCaptures(CallbackServerContext* ctx,
                                                        const v1::ListCapturesRequest* req,
                                                        v1::ListCapturesResponse* resp) {
  CatalogueQuery q;
  q.subject_id = req->subject_id();
  q.state = req->state();
  q.kind = req->kind();
  q.session_id = req->session_id();
  q.run_id = req->run_id();
  q.limit = req->limit();
  auto rows = query_.list(q);
  if (rows.ok())
    for (const auto& r : *rows) toProto(r, resp->add_captures());
  return finishUnary(ctx, rows.status());
}

grpc::ServerUnaryReactor* CapturesService::DeleteCapture(CallbackServerContext* ctx,
                                                         const v1::DeleteCaptureRequest* req,
                                                         v1::DeleteCaptureResponse*) {
  if (!isValidCaptureId(req->id()))
    return finishUnary(ctx, absl::InvalidArgumentError(fmt::format("'{}' is not a capture id", req->id())));
  return finishUnary(ctx, controller_.deleteCapture(req->id(), req->force()));
}

grpc::ServerWriteReactor<v1::FileChunk>* CapturesService::DownloadFile(CallbackServerContext*,
                                                                       const v1::DownloadFileRequest* req) {
  auto file = query_.file(req->capture_id(), req->path());
  if (!file.ok()) return new RejectedStream<v1::FileChunk>(toGrpc(file.status()));
  return new FileStream(file->path, req->offset(), file->sha256);
}

grpc::ServerWriteReactor<v1::CaptureEvent>* CapturesService::ProcessCapture(
    CallbackServerContext*, const v1::ProcessCaptureRequest* req) {
  auto* stream = new EventStream(controller_.events(), true);
  if (!isValidCaptureId(req->id())) {
    stream->reject(
        grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "'" + req->id() + "' is not a capture id"));
    return stream;
  }
  uint64_t token = 0;
  Status st = controller_.process(req->id(), stream->callback(), &token);
  if (st.ok())
    stream->attach(token);
  else
    stream->reject(toGrpc(st));
  return stream;
}

}  // namespace mvhsi::daemon
