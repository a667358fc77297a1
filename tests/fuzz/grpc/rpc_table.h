// SPDX-License-Identifier: Apache-2.0
// Every RPC of the mvhsi.v1 services as one row: how to send it serialized request bytes over a channel
// and read its answer to the end (a stream: a few messages within a deadline, then cancelled). The gRPC
// request fuzz target (grpc_requests_fuzz.cpp) and its seed writer share the table, so that a seed's first
// byte names the same RPC in both.
#pragma once

#include <google/protobuf/message.h>
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "mvhsi/v1/captures.grpc.pb.h"
#include "mvhsi/v1/daemon.grpc.pb.h"
#include "mvhsi/v1/devices.grpc.pb.h"
#include "mvhsi/v1/preview.grpc.pb.h"
#include "mvhsi/v1/protocols.grpc.pb.h"
#include "mvhsi/v1/scenes.grpc.pb.h"

namespace mvhsi::fuzz {

struct Stubs {
  explicit Stubs(const std::shared_ptr<grpc::Channel>& channel);
  std::unique_ptr<v1::Captures::Stub> captures;
  std::unique_ptr<v1::Daemon::Stub> daemon;
  std::unique_ptr<v1::Devices::Stub> devices;
  std::unique_ptr<v1::Preview::Stub> preview;
  std::unique_ptr<v1::Protocols::Stub> protocols;
  std::unique_ptr<v1::Scenes::Stub> scenes;
};

// Seeds cannot know the ids the daemon will make: a top-level or nested string field that reads exactly
// kCapturePlaceholder is replaced by a real capture id before the request is sent.
inline constexpr std::string_view kCapturePlaceholder = "@capture";

struct Rpc {
  std::string name;  // "Captures.StartCapture"
  // Parses `request` as the RPC's request message (false when it is not one: gRPC itself would refuse it
  // before any handler ran) and sends it; the answer's status.
  std::function<bool(Stubs&, std::string_view request, const std::string& capture_id, grpc::Status* status)>
      send;
};

// Replaces kCapturePlaceholder in every string field of `message` (recursively) by `capture_id`.
void substituteCaptureId(google::protobuf::Message& message, const std::string& capture_id);

// Every RPC, in a fixed order (append new ones at the end: seeds name RPCs by their index).
const std::vector<Rpc>& rpcTable();

// How long one call may take before the harness gives up on it. Live streams (status, devices) never end
// by themselves and cost their whole deadline; a capture on the zero-latency rig takes ~0.1 s.
inline constexpr std::chrono::milliseconds kCallDeadline{2000};
inline constexpr std::chrono::milliseconds kStreamDeadline{600};
inline constexpr int kMaxStreamMessages = 8;

}  // namespace mvhsi::fuzz
