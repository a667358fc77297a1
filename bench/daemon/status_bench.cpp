// SPDX-License-Identifier: Apache-2.0
// Daemon.GetStatus latency on loopback while 100 clients hold WatchStatus streams open and captures run back
// to back (zero-latency simulated rig, paper frame sizes: the disk is busy all the time), against the same
// RPC on an idle daemon with no streams, measured in the same run. Goal: p99 < 5 ms under load.
#include <benchmark/benchmark.h>
#include <grpcpp/grpcpp.h>
#include <spdlog/sinks/null_sink.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <thread>

#include "daemon/controller/capture_controller.h"
#include "daemon/devices/device_manager.h"
#include "daemon/preview/preview_hub.h"
#include "daemon/protocol/controller_run_rig.h"
#include "daemon/server/daemon_server.h"
#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"
#include "drivers/rig/rig.h"
#include "mvhsi/v1/captures.grpc.pb.h"
#include "mvhsi/v1/daemon.grpc.pb.h"

namespace {

using namespace mvhsi;
using namespace mvhsi::daemon;
namespace fs = std::filesystem;
namespace pb = mvhsi::v1;
using Clk = std::chrono::steady_clock;

constexpr const char* kRig = R"(
rig: {name: bench-rig}
simulation: {renderer: synthetic, zero_latency: true}
devices:
  dslr: {backend: sim, width: 4288, height: 2848}
  ccd: {backend: sim, width: 1344, height: 1024}
  lctf: {backend: sim}
  lamp: {backend: sim}
processing: {enabled: false}
)";

struct Percentiles {
  double p50_us, p99_us, max_us;
};

// At least `samples` calls, and on until `more()` is false.
template <typename F>
Percentiles measure(pb::Daemon::Stub& stub, int samples, F&& more) {
  std::vector<double> us;
  us.reserve(size_t(samples));
  for (int i = 0; i < samples || more(); ++i) {
    grpc::ClientContext ctx;
    pb::DaemonStatus s;
    const auto t0 = Clk::now();
    const grpc::Status st = stub.GetStatus(&ctx, pb::GetStatusRequest{}, &s);
    const auto t1 = Clk::now();
    if (st.ok()) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  std::sort(us.begin(), us.end());
  auto at = [&](double q) { return us[std::min(us.size() - 1, size_t(q * double(us.size())))]; };
  return {at(0.50), at(0.99), us.back()};
}

void BM_StatusLatencyUnderLoad(benchmark::State& state) {
  const int kStreams = 100, kSamples = 2000;
  const fs::path dir = fs::temp_directory_path() / ("mvhsi-bench-status-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  SteadyClock clock;
  auto log = std::make_shared<spdlog::logger>("b", std::make_shared<spdlog::sinks::null_sink_mt>());
  auto root = *drivers::parseYaml(kRig, "bench.yaml");
  drivers::RigOptions o;
  o.clock = &clock;
  for (const auto& s : daemonSections()) o.other_top_level_keys.insert(s);
  DaemonConfig config = *parseDaemonConfig(root, "bench.yaml");
  DeviceManager devices(*drivers::buildRig(root, "bench.yaml", ".", o), clock);
  (void)devices.openAll();
  CaptureStore store(dir);
  (void)store.init();
  auto catalogue = *Catalogue::open(store.cataloguePath());
  PreviewHub preview(devices, config.preview, clock, log);
  CaptureController controller(devices, store, *catalogue, config, clock, log, &preview);
  protocol::RunStore runs(store.root());
  protocol::ControllerRunRig run_rig(controller, devices, store, config.sequencer, "");
  protocol::ProtocolRunner runner(run_rig, runs, clock, {}, log);
  DaemonServer server(ServerParts{devices, store, *catalogue, controller, preview, clock, runner},
                      ServerInfo{"127.0.0.1:0", "bench.yaml", config.preview, ServerConfig{}}, log);
  if (!server.start().ok()) {
    state.SkipWithError("server did not start");
    return;
  }
  const std::string addr = "127.0.0.1:" + std::to_string(server.port());
  auto channel = grpc::CreateChannel(addr, grpc::InsecureChannelCredentials());
  auto stub = pb::Daemon::NewStub(channel);

  for (auto _ : state) {
    const Percentiles idle = measure(*stub, kSamples, [] { return false; });

    // 100 clients, each with its own channel and a WatchStatus stream at 0.1 s.
    std::atomic<bool> stop{false};
    std::atomic<int64_t> status_messages{0};
    std::vector<std::unique_ptr<grpc::ClientContext>> contexts(kStreams);
    std::vector<std::thread> watchers;
    for (int i = 0; i < kStreams; ++i) {
      contexts[size_t(i)] = std::make_unique<grpc::ClientContext>();
      watchers.emplace_back([&, i] {
        grpc::ChannelArguments args;
        args.SetInt("grpc.channel_id", i);  // a separate connection per client
        auto ch = grpc::CreateCustomChannel(addr, grpc::InsecureChannelCredentials(), args);
        auto s = pb::Daemon::NewStub(ch);
        pb::WatchStatusRequest req;
        req.set_interval_s(0.1);
        auto reader = s->WatchStatus(contexts[size_t(i)].get(), req);
        pb::DaemonStatus msg;
        while (reader->Read(&msg)) status_messages.fetch_add(1);
        reader->Finish();
      });
    }
    // Captures back to back on another connection.
    std::atomic<int> captures{0};
    std::thread capturer([&] {
      auto ch = grpc::CreateCustomChannel(addr, grpc::InsecureChannelCredentials(), grpc::ChannelArguments());
      auto c = pb::Captures::NewStub(ch);
      while (!stop.load()) {
        grpc::ClientContext ctx;
        pb::StartCaptureRequest req;
        req.set_skip_processing(true);
        auto reader = c->StartCapture(&ctx, req);
        pb::CaptureEvent e;
        std::string id;
        while (reader->Read(&e)) id = e.capture_id();
        if (reader->Finish().ok()) ++captures;
        if (!id.empty()) {
          grpc::ClientContext dctx;
          pb::DeleteCaptureRequest d;
          d.set_id(id);
          pb::DeleteCaptureResponse resp;
          c->DeleteCapture(&dctx, d, &resp);
        }
      }
    });
    // Let the streams connect and the first capture start.
    while (controller.status().state != "capturing")
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    // Sample across two whole captures (DSLR shot, five frames, manifests, catalogue: all the disk traffic).
    const Percentiles loaded = measure(*stub, kSamples, [&] { return captures.load() < 2; });
    stop.store(true);
    for (auto& c : contexts) c->TryCancel();
    for (auto& t : watchers) t.join();
    capturer.join();
    state.SetIterationTime(loaded.p99_us / 1e6);
    state.counters["idle_p50_us"] = idle.p50_us;
    state.counters["idle_p99_us"] = idle.p99_us;
    state.counters["load_p50_us"] = loaded.p50_us;
    state.counters["load_p99_us"] = loaded.p99_us;
    state.counters["load_max_us"] = loaded.max_us;
    state.counters["p99_load_over_idle"] = loaded.p99_us / idle.p99_us;
    state.counters["captures_during"] = captures.load();
    state.counters["stream_msgs"] = double(status_messages.load());
  }
  server.shutdown(std::chrono::milliseconds(500));
  controller.shutdown("bench done");
  fs::remove_all(dir);
}
BENCHMARK(BM_StatusLatencyUnderLoad)->Iterations(1)->UseManualTime()->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
