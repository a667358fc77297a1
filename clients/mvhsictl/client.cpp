// SPDX-License-Identifier: Apache-2.0
#include "client.h"

#include <iostream>

namespace mvhsi::ctl {

Client::Client(const std::string& server, double timeout_s,
               std::shared_ptr<grpc::ChannelCredentials> credentials, std::string token)
    : server_(server), timeout_s_(timeout_s), token_(std::move(token)) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(16 << 20);
  channel_ = grpc::CreateCustomChannel(server, std::move(credentials), args);
  devices = v1::Devices::NewStub(channel_);
  captures = v1::Captures::NewStub(channel_);
  daemon = v1::Daemon::NewStub(channel_);
  preview = v1::Preview::NewStub(channel_);
  scenes = v1::Scenes::NewStub(channel_);
  protocols = v1::Protocols::NewStub(channel_);
}

std::unique_ptr<grpc::ClientContext> Client::context(bool streaming) const {
  auto ctx = std::make_unique<grpc::ClientContext>();
  if (!token_.empty()) ctx->AddMetadata("authorization", "Bearer " + token_);
  // Streams last as long as the capture; unary calls get the --timeout deadline.
  if (!streaming)
    ctx->set_deadline(std::chrono::system_clock::now() +
                      std::chrono::milliseconds(static_cast<int64_t>(timeout_s_ * 1000)));
  return ctx;
}

std::string codeName(grpc::StatusCode code) {
  switch (code) {
    case grpc::OK:
      return "OK";
    case grpc::CANCELLED:
      return "CANCELLED";
    case grpc::UNKNOWN:
      return "UNKNOWN";
    case grpc::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::ALREADY_EXISTS:
      return "ALREADY_EXISTS";
    case grpc::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    case grpc::ABORTED:
      return "ABORTED";
    case grpc::OUT_OF_RANGE:
      return "OUT_OF_RANGE";
    case grpc::UNIMPLEMENTED:
      return "UNIMPLEMENTED";
    case grpc::INTERNAL:
      return "INTERNAL";
    case grpc::UNAVAILABLE:
      return "UNAVAILABLE";
    case grpc::DATA_LOSS:
      return "DATA_LOSS";
    case grpc::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    default:
      return "CODE_" + std::to_string(int(code));
  }
}

int reportError(const grpc::Status& status, const std::string& server) {
  std::string msg = status.error_message();
  if (status.error_code() == grpc::UNAVAILABLE &&
      (msg.find("failed to connect") != std::string::npos ||
       msg.find("Connection refused") != std::string::npos ||
       msg.find("connections to all backends failing") != std::string::npos))
    msg =
        "cannot reach mvhsid at " + server + " (is it running? check --server; a TLS mvhsid needs --tls-ca)";
  if (status.error_code() == grpc::UNAVAILABLE &&
      (msg.find("handshake") != std::string::npos || msg.find("SSL") != std::string::npos ||
       msg.find("ssl") != std::string::npos))
    msg +=
        " (TLS: does --tls-ca hold the CA that signed mvhsid's certificate, and does --server use the name "
        "in it? a mutual-TLS mvhsid also needs --tls-cert/--tls-key)";
  if (status.error_code() == grpc::DEADLINE_EXCEEDED && msg == "Deadline Exceeded")
    msg = "no answer from mvhsid at " + server + " within the --timeout";
  for (char& c : msg)
    if (c == '\n') c = ' ';
  std::cerr << "mvhsictl: " << codeName(status.error_code()) << ": " << msg << "\n";
  return kExitRpcError;
}

}  // namespace mvhsi::ctl
