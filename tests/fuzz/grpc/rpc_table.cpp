// SPDX-License-Identifier: Apache-2.0
#include "tests/fuzz/grpc/rpc_table.h"

namespace mvhsi::fuzz {
namespace {

std::unique_ptr<grpc::ClientContext> callContext(std::chrono::milliseconds deadline) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + deadline);
  return ctx;
}

template <typename Request>
bool parse(std::string_view bytes, const std::string& capture_id, Request* request) {
  if (!request->ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) return false;
  substituteCaptureId(*request, capture_id);
  return true;
}

template <typename Stub, typename Request, typename Response>
Rpc unary(std::string name, std::unique_ptr<Stub> Stubs::*stub,
          grpc::Status (Stub::*method)(grpc::ClientContext*, const Request&, Response*)) {
  return {std::move(name), [stub, method](Stubs& s, std::string_view bytes, const std::string& capture_id,
                                          grpc::Status* status) {
            Request request;
            if (!parse(bytes, capture_id, &request)) return false;
            Response response;
            auto ctx = callContext(kCallDeadline);
            *status = ((*(s.*stub)).*method)(ctx.get(), request, &response);
            return true;
          }};
}

template <typename Stub, typename Request, typename Response>
Rpc stream(std::string name, std::unique_ptr<Stub> Stubs::*stub,
           std::unique_ptr<grpc::ClientReader<Response>> (Stub::*method)(grpc::ClientContext*,
                                                                         const Request&)) {
  return {std::move(name), [stub, method](Stubs& s, std::string_view bytes, const std::string& capture_id,
                                          grpc::Status* status) {
            Request request;
            if (!parse(bytes, capture_id, &request)) return false;
            auto ctx = callContext(kStreamDeadline);
            auto reader = ((*(s.*stub)).*method)(ctx.get(), request);
            Response message;
            int read = 0;
            while (read < kMaxStreamMessages && reader->Read(&message)) ++read;
            if (read == kMaxStreamMessages) ctx->TryCancel();  // a live stream (status, preview) never ends
            *status = reader->Finish();
            return true;
          }};
}

std::vector<Rpc> makeTable() {
  using C = v1::Captures::Stub;
  using D = v1::Daemon::Stub;
  using V = v1::Devices::Stub;
  using P = v1::Protocols::Stub;
  using S = v1::Scenes::Stub;
  return {
      stream("Captures.StartCapture", &Stubs::captures, &C::StartCapture),
      stream("Captures.WatchCapture", &Stubs::captures, &C::WatchCapture),
      unary("Captures.AbortCapture", &Stubs::captures, &C::AbortCapture),
      unary("Captures.GetCapture", &Stubs::captures, &C::GetCapture),
      unary("Captures.ListCaptures", &Stubs::captures, &C::ListCaptures),
      unary("Captures.DeleteCapture", &Stubs::captures, &C::DeleteCapture),
      stream("Captures.DownloadFile", &Stubs::captures, &C::DownloadFile),
      stream("Captures.ProcessCapture", &Stubs::captures, &C::ProcessCapture),
      unary("Captures.AcknowledgePrompt", &Stubs::captures, &C::AcknowledgePrompt),
      unary("Daemon.GetStatus", &Stubs::daemon, &D::GetStatus),
      stream("Daemon.WatchStatus", &Stubs::daemon, &D::WatchStatus),
      unary("Devices.ListDevices", &Stubs::devices, &V::ListDevices),
      unary("Devices.GetDevice", &Stubs::devices, &V::GetDevice),
      unary("Devices.SetProperty", &Stubs::devices, &V::SetProperty),
      stream("Devices.WatchDevices", &Stubs::devices, &V::WatchDevices),
      stream("Preview.StreamPreview", &Stubs::preview, &v1::Preview::Stub::StreamPreview),
      unary("Protocols.ListProtocols", &Stubs::protocols, &P::ListProtocols),
      unary("Protocols.ValidateProtocol", &Stubs::protocols, &P::ValidateProtocol),
      unary("Protocols.StartRun", &Stubs::protocols, &P::StartRun),
      unary("Protocols.PauseRun", &Stubs::protocols, &P::PauseRun),
      unary("Protocols.ResumeRun", &Stubs::protocols, &P::ResumeRun),
      unary("Protocols.StopRun", &Stubs::protocols, &P::StopRun),
      unary("Protocols.AbortRun", &Stubs::protocols, &P::AbortRun),
      unary("Protocols.AckPrompt", &Stubs::protocols, &P::AckPrompt),
      stream("Protocols.WatchRun", &Stubs::protocols, &P::WatchRun),
      unary("Protocols.GetRun", &Stubs::protocols, &P::GetRun),
      unary("Protocols.ListRuns", &Stubs::protocols, &P::ListRuns),
      stream("Protocols.DownloadRunFile", &Stubs::protocols, &P::DownloadRunFile),
      unary("Scenes.ListScenes", &Stubs::scenes, &S::ListScenes),
      unary("Scenes.LoadScene", &Stubs::scenes, &S::LoadScene),
      unary("Captures.CancelProcessing", &Stubs::captures, &C::CancelProcessing),
  };
}

}  // namespace

void substituteCaptureId(google::protobuf::Message& message, const std::string& capture_id) {
  using google::protobuf::FieldDescriptor;
  const auto* reflection = message.GetReflection();
  std::vector<const FieldDescriptor*> fields;
  reflection->ListFields(message, &fields);
  for (const FieldDescriptor* f : fields) {
    if (f->is_repeated() || f->is_map()) continue;  // the ids are singular fields
    if (f->cpp_type() == FieldDescriptor::CPPTYPE_STRING &&
        reflection->GetString(message, f) == kCapturePlaceholder)
      reflection->SetString(&message, f, capture_id);
    else if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE)
      substituteCaptureId(*reflection->MutableMessage(&message, f), capture_id);
  }
}

Stubs::Stubs(const std::shared_ptr<grpc::Channel>& channel)
    : captures(v1::Captures::NewStub(channel)),
      daemon(v1::Daemon::NewStub(channel)),
      devices(v1::Devices::NewStub(channel)),
      preview(v1::Preview::NewStub(channel)),
      protocols(v1::Protocols::NewStub(channel)),
      scenes(v1::Scenes::NewStub(channel)) {}

const std::vector<Rpc>& rpcTable() {
  static const std::vector<Rpc> table = makeTable();
  return table;
}

}  // namespace mvhsi::fuzz
