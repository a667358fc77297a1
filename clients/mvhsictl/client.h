// SPDX-License-Identifier: Apache-2.0
// mvhsictl's connection to mvhsid: stubs of every mvhsi.v1 service and the one-line error convention.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

#include "mvhsi/v1/captures.grpc.pb.h"
#include "mvhsi/v1/daemon.grpc.pb.h"
#include "mvhsi/v1/devices.grpc.pb.h"
#include "mvhsi/v1/preview.grpc.pb.h"
#include "mvhsi/v1/protocols.grpc.pb.h"
#include "mvhsi/v1/scenes.grpc.pb.h"

namespace mvhsi::ctl {

// Exit codes.
inline constexpr int kExitOk = 0;
inline constexpr int kExitRpcError = 1;    // the daemon refused or failed (message on stderr)
inline constexpr int kExitUsage = 2;       // bad command line
inline constexpr int kExitIncomplete = 3;  // a capture or run ended aborted/failed; a checksum did not match

class Client {
 public:
  // `credentials`: the channel's (plaintext or TLS); `token`: sent as `authorization: Bearer` ("" = none).
  Client(const std::string& server, double timeout_s, std::shared_ptr<grpc::ChannelCredentials> credentials,
         std::string token);

  std::unique_ptr<grpc::ClientContext> context(bool streaming = false) const;
  const std::string& server() const { return server_; }

  std::unique_ptr<v1::Devices::Stub> devices;
  std::unique_ptr<v1::Captures::Stub> captures;
  std::unique_ptr<v1::Daemon::Stub> daemon;
  std::unique_ptr<v1::Preview::Stub> preview;
  std::unique_ptr<v1::Scenes::Stub> scenes;
  std::unique_ptr<v1::Protocols::Stub> protocols;

 private:
  std::string server_;
  double timeout_s_;
  std::string token_;
  std::shared_ptr<grpc::Channel> channel_;
};

// "mvhsictl: UNAVAILABLE: cannot reach mvhsid at 127.0.0.1:50051 (is it running?)": one line on stderr.
int reportError(const grpc::Status& status, const std::string& server);
std::string codeName(grpc::StatusCode code);

}  // namespace mvhsi::ctl
