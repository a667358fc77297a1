// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/captures_service.h"

#include "daemon/controller/request_checks.h"
#include "daemon/server/conversions.h"
#include "daemon/server/streams.h"
#include "daemon/server/unary.h"

namespace mvhsi::daemon {

using grpc::CallbackServerContext;

grpc::ServerWriteReactor<v1::CaptureEvent>* CapturesService::StartCapture(
    CallbackServerContext* ctx, const v1::StartCaptureRequest* req) {
  auto slot = gate_.admit(*ctx);
  if (!slot.ok()) return new RejectedStream<v1::CaptureEvent>(toGrpc(slot.status()));
  auto* stream = new EventStream(controller_.events(), req->wait_for_processing());
  stream->holdSlot(std::move(*slot));
  auto request = fromProto(*req);
  if (!request.ok()) {
    stream->reject(toGrpc(request.status()));
    return stream;
  }
  uint64_t token = 0;
  auto id = controller_.start(*request, req->skip_processing(), stream->callback(), &token);
  if (id.ok())
    stream->attach(token);
  else
    stream->reject(toGrpc(id.status()));
  return stream;
}

grpc::ServerWriteReactor<v1::CaptureEvent>* CapturesService::WatchCapture(
    CallbackServerContext* ctx, const v1::WatchCaptureRequest* req) {
  auto slot = gate_.admit(*ctx);
  if (!slot.ok()) return new RejectedStream<v1::CaptureEvent>(toGrpc(slot.status()));
  auto* stream = new EventStream(controller_.events(), req->include_processing());
  stream->holdSlot(std::move(*slot));
  uint64_t token = 0;
  auto final_events = controller_.watch(req->id(), req->include_processing(), stream->callback(), &token);
  if (!final_events.ok())
    stream->reject(toGrpc(final_events.status()));
  else if (!final_events->empty())
    stream->finalOnly(*final_events);
  else
    stream->attach(token);
  return stream;
}

grpc::ServerUnaryReactor* CapturesService::AbortCapture(CallbackServerContext* ctx,
                                                        const v1::AbortCaptureRequest* req,
                                                        v1::AbortCaptureResponse* resp) {
  auto id = controller_.abort(req->id(), req->reason());
  if (id.ok()) resp->set_capture_id(*id);
  return finishUnary(ctx, id.status());
}

grpc::ServerUnaryReactor* CapturesService::AcknowledgePrompt(CallbackServerContext* ctx,
                                                             const v1::AcknowledgePromptRequest* req,
                                                             v1::AcknowledgePromptResponse* resp) {
  auto p = controller_.acknowledgePrompt(req->capture_id(), req->prompt_id());
  if (p.ok()) {
    resp->set_capture_id(p->owner);
    resp->set_prompt_id(p->id);
    resp->set_action(toString(p->action));
    resp->set_text(p->text);
  }
  return finishUnary(ctx, p.status());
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
  auto q = fromProto(*req);
  if (!q.ok()) return finishUnary(ctx, q.status());
  auto rows = query_.list(*q);
  if (rows.ok())
    for (const auto& r : *rows) toProto(r, resp->add_captures());
  return finishUnary(ctx, rows.status());
}

grpc::ServerUnaryReactor* CapturesService::DeleteCapture(CallbackServerContext* ctx,
                                                         const v1::DeleteCaptureRequest* req,
                                                         v1::DeleteCaptureResponse*) {
  if (Status st = checkCaptureId("id", req->id()); !st.ok()) return finishUnary(ctx, st);
  return finishUnary(ctx, controller_.deleteCapture(req->id(), req->force()));
}

grpc::ServerWriteReactor<v1::FileChunk>* CapturesService::DownloadFile(CallbackServerContext* ctx,
                                                                       const v1::DownloadFileRequest* req) {
  if (Status st = checkCaptureId("capture_id", req->capture_id()); !st.ok())
    return new RejectedStream<v1::FileChunk>(toGrpc(st));
  auto slot = gate_.admit(*ctx);
  if (!slot.ok()) return new RejectedStream<v1::FileChunk>(toGrpc(slot.status()));
  auto file = query_.file(req->capture_id(), req->path());
  if (!file.ok()) return new RejectedStream<v1::FileChunk>(toGrpc(file.status()));
  auto* stream = new FileStream(file->path, req->offset(), file->sha256);
  stream->holdSlot(std::move(*slot));
  return stream;
}

grpc::ServerWriteReactor<v1::CaptureEvent>* CapturesService::ProcessCapture(
    CallbackServerContext* ctx, const v1::ProcessCaptureRequest* req) {
  auto slot = gate_.admit(*ctx);
  if (!slot.ok()) return new RejectedStream<v1::CaptureEvent>(toGrpc(slot.status()));
  auto* stream = new EventStream(controller_.events(), true);
  stream->holdSlot(std::move(*slot));
  if (Status st = checkCaptureId("id", req->id()); !st.ok()) {
    stream->reject(toGrpc(st));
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

// Answers when the processing has ended (the controller calls back from its processing thread), without
// holding a gRPC thread while the child is stopped.
grpc::ServerUnaryReactor* CapturesService::CancelProcessing(CallbackServerContext* ctx,
                                                            const v1::CancelProcessingRequest* req,
                                                            v1::CancelProcessingResponse* resp) {
  auto* reactor = ctx->DefaultReactor();
  const std::string id = req->id();
  Status st = controller_.cancelProcessing(
      id, req->reason(),
      [reactor, resp, id](ProcessingState previous, ProcessingState final_state, const std::string& error) {
        resp->set_capture_id(id);
        resp->set_previous_state(toProto(previous));
        resp->set_state(toProto(final_state));
        resp->set_error(error);
        reactor->Finish(grpc::Status::OK);
      });
  if (!st.ok()) reactor->Finish(toGrpc(st));
  return reactor;
}

}  // namespace mvhsi::daemon
