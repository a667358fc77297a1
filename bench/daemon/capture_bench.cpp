// SPDX-License-Identifier: Apache-2.0
// Sequencer + storage overhead of a 5-wavelength capture with zero-latency simulated devices (paper sizes:
// 4288×2848 RGB DSLR shot, 1344×1024 CCD frames), against the bare file-writing baseline measured in the
// same iteration: the same six frames encoded as TIFF, written atomically (fsync + rename + dir fsync) and
// checksummed, without sequencer, manifest or catalogue. Rendering is the simulated devices' own work, so it
// is timed separately and subtracted too.
//   overhead_ms = capture_ms − bare_write_ms − render_ms        goal: < 50 ms
// fsync_ms (this disk's fsync latency, same run) puts it in context: crash safety costs 8 fsyncs per capture
// beyond the frames' own (see the counter's comment).
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spdlog/sinks/null_sink.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "core/base/sha256.h"
#include "daemon/sequencer/sequencer.h"
#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"
#include "drivers/rig/rig.h"

namespace {

using namespace mvhsi;
using namespace mvhsi::daemon;
namespace fs = std::filesystem;
using Clk = std::chrono::steady_clock;

constexpr const char* kRig = R"(
rig: {name: bench-rig}
simulation: {renderer: synthetic, zero_latency: true}
devices:
  dslr: {backend: sim, width: 4288, height: 2848}
  ccd: {backend: sim, width: 1344, height: 1024}
  lctf: {backend: sim}
  lamp: {backend: sim}
)";

double ms(Clk::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// This disk's fsync latency, for context: the overhead is mostly the manifest rewrites' fsyncs.
double fsyncMs(const fs::path& dir) {
  const fs::path f = dir / "fsync-probe";
  double total = 0;
  for (int i = 0; i < 20; ++i) {
    const int fd = ::open(f.c_str(), O_CREAT | O_WRONLY | O_TRUNC, 0644);
    (void)!::write(fd, "0123456789", 10);
    auto t0 = Clk::now();
    ::fsync(fd);
    total += ms(Clk::now() - t0);
    ::close(fd);
  }
  fs::remove(f);
  return total / 20;
}

void BM_CaptureOverhead(benchmark::State& state) {
  const fs::path dir = fs::temp_directory_path() / ("mvhsi-bench-capture-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  SteadyClock clock;
  drivers::RigOptions o;
  o.clock = &clock;
  auto rig = *drivers::buildRig(*drivers::parseYaml(kRig, "bench.yaml"), "bench.yaml", ".", o);
  (void)rig->openAll();
  CaptureStore store(dir / "data");
  (void)store.init();
  auto catalogue = *Catalogue::open(store.cataloguePath());
  RigDevices devices;
  devices.dslr = rig->dslr();
  devices.ccd = rig->ccd();
  devices.lctf = rig->lctf();
  devices.lamp = rig->lamp();
  devices.white_target = rig->whiteTarget();
  SequencerConfig config;  // 5 wavelengths, 0.2 s (zero latency: no waiting)
  Sequencer sequencer(devices, store, catalogue.get(), config, 0, clock,
                      std::make_shared<spdlog::logger>("b", std::make_shared<spdlog::sinks::null_sink_mt>()));
  CaptureStore bare(dir / "bare");
  (void)bare.init();
  double capture_total = 0, bare_total = 0, render_total = 0;
  std::vector<double> overheads;  // per iteration: capture − (bare write + render) of the same iteration
  int n = 0;
  for (auto _ : state) {
    // Baseline: the same frames, rendered beforehand (render time recorded), written the bare way.
    auto baseline = [&] {
      auto t0 = Clk::now();
      drivers::StillImage still = *rig->dslr()->capture();
      std::vector<cv::Mat> frames;
      for (double nm : config.wavelengths_nm) {
        (void)rig->lctf()->setWavelength(nm);
        frames.push_back(rig->ccd()->snap(std::chrono::seconds(5))->pixels);
      }
      auto t1 = Clk::now();
      const std::string id = makeCaptureId(clock.wallNow());
      (void)bare.createCapture(id);
      benchmark::DoNotOptimize(bare.writeTiff(id, "dslr/multiview.tiff", still.rgb, "dslr", {}));
      for (size_t i = 0; i < frames.size(); ++i)
        benchmark::DoNotOptimize(
            bare.writeTiff(id, fmt::format("spectral/band_{:02}.tiff", i), frames[i], "band", {}));
      auto t2 = Clk::now();
      render_total += ms(t1 - t0);
      bare_total += ms(t2 - t1);
      (void)bare.deleteCapture(id);  // keep the disk from filling over many iterations
    };
    // The real thing.
    auto capture = [&] {
      auto plan = sequencer.plan(CaptureRequest{});
      CaptureControl control;
      auto t3 = Clk::now();
      CaptureResult r = sequencer.run(*plan, control, [](const ProgressEvent&) {});
      auto t4 = Clk::now();
      if (r.state != CaptureState::Complete) state.SkipWithError(r.error.c_str());
      state.SetIterationTime(std::chrono::duration<double>(t4 - t3).count());
      capture_total += ms(t4 - t3);
      (void)store.deleteCapture(r.id);
    };
    // Alternate the order, so page-cache writeback and CPU-cache effects fall on both equally.
    const double before = capture_total - bare_total - render_total;
    if (n % 2 == 0) {
      baseline();
      capture();
    } else {
      capture();
      baseline();
    }
    overheads.push_back(capture_total - bare_total - render_total - before);
    ++n;
  }
  std::sort(overheads.begin(), overheads.end());
  state.counters["capture_ms"] = capture_total / n;
  state.counters["bare_write_ms"] = bare_total / n;
  state.counters["render_ms"] = render_total / n;
  state.counters["overhead_ms"] = (capture_total - bare_total - render_total) / n;
  // The median of the paired per-iteration differences: robust to other processes' disk bursts.
  state.counters["overhead_median_ms"] = overheads[overheads.size() / 2];
  state.counters["capture_over_bare"] = capture_total / (bare_total + render_total);
  // Beyond the baseline a capture does 1 + 5 per-step manifest writes (1 fsync each), the final manifest
  // (2: file + directory) and two catalogue commits (no fsync): 8 fsyncs.
  state.counters["fsync_ms"] = fsyncMs(dir);
  fs::remove_all(dir);
}
BENCHMARK(BM_CaptureOverhead)->Iterations(12)->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
