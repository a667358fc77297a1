// SPDX-License-Identifier: Apache-2.0
// The daemon's gRPC request handlers, against a whole in-process mvhsid on the simulated rig (zero latency;
// tests/fuzz/grpc/fuzz_daemon.h). An input is one request: its first byte picks the RPC
// (tests/fuzz/grpc/rpc_table.h), the rest is the request message in protobuf wire format, so byte-level
// mutation of the serialized seeds changes fields, lengths and unknown tags. Debian 12 has no
// libprotobuf-mutator; this is the structure-unaware form of the same idea. A handler may refuse anything,
// but after every input the daemon must still answer, and nothing outside its data root may be touched.
#include <google/protobuf/stubs/logging.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string_view>

#include "tests/fuzz/fuzz_support.h"
#include "tests/fuzz/grpc/fuzz_daemon.h"
#include "tests/fuzz/grpc/rpc_table.h"

namespace {

// A complete capture with white and dark frames, so that requests naming a capture (through the seeds'
// placeholder) reach the handlers' paths for a real one.
std::string firstCapture(mvhsi::fuzz::Stubs& stubs) {
  mvhsi::v1::StartCaptureRequest request;
  request.set_white(true);
  request.set_dark(true);
  request.set_skip_processing(true);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto reader = stubs.captures->StartCapture(&ctx, request);
  mvhsi::v1::CaptureEvent event;
  std::string id;
  while (reader->Read(&event)) id = event.capture_id();
  const grpc::Status st = reader->Finish();
  if (!st.ok() || id.empty()) {
    std::fprintf(stderr, "grpc_requests fuzz harness: the first capture failed: %s\n",
                 st.error_message().c_str());
    std::abort();
  }
  return id;
}

struct Harness {
  mvhsi::fuzz::FuzzDaemon daemon;
  std::shared_ptr<grpc::Channel> channel =
      grpc::CreateChannel("127.0.0.1:" + std::to_string(daemon.port()), grpc::InsecureChannelCredentials());
  mvhsi::fuzz::Stubs stubs{channel};
  std::string capture_id = firstCapture(stubs);
};

Harness& harness() {
  // Mutated strings are often not UTF-8: protobuf refuses them (as the server would) and logs each one.
  google::protobuf::SetLogHandler([](google::protobuf::LogLevel, const char*, int, const std::string&) {});
  static Harness h;  // libFuzzer calls the entry point millions of times: one daemon for the process
  return h;
}

void checkStillServing(Harness& h, const std::string& rpc) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  mvhsi::v1::DaemonStatus status;
  const grpc::Status st = h.stubs.daemon->GetStatus(&ctx, mvhsi::v1::GetStatusRequest(), &status);
  if (!st.ok()) {
    std::fprintf(stderr, "after %s the daemon no longer answers GetStatus: %s\n", rpc.c_str(),
                 st.error_message().c_str());
    std::abort();
  }
  if (!std::filesystem::exists(h.daemon.sentinel())) {
    std::fprintf(stderr, "%s removed a file outside the data root\n", rpc.c_str());
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  Harness& h = harness();
  const auto& table = mvhsi::fuzz::rpcTable();
  const auto& rpc = table[data[0] % table.size()];
  grpc::Status status;
  const std::string_view request(reinterpret_cast<const char*>(data + 1), size - 1);
  if (!rpc.send(h.stubs, request, h.capture_id, &status)) return 0;  // not a message of that type
  if (status.error_code() == grpc::StatusCode::UNKNOWN || status.error_code() == grpc::StatusCode::INTERNAL) {
    // A handler that threw or failed without saying why: a finding (every refusal must name what is wrong).
    std::fprintf(stderr, "%s answered %d: %s\n", rpc.name.c_str(), static_cast<int>(status.error_code()),
                 status.error_message().c_str());
    std::abort();
  }
  h.daemon.settle();
  checkStillServing(h, rpc.name);
  return 0;
}
