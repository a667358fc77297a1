// SPDX-License-Identifier: Apache-2.0
// The pipelined sweep against its physical floor, on the simulated rig with the timings of
// daemon/config/sim-rig.yaml (paper sizes: 4288×2848 DSLR, 1344×1024 CCD, 110 ms read-out, 50 ms LCTF settle,
// 300 ms lamp warm-up, 80 ms shutter lag, 1.2 s DSLR transfer). A subject capture in lctf mode, 5 bands:
//
//   floor = lamp warm-up + DSLR shutter lag + DSLR shutter + Σ (exposure + read-out)
//           + what is left of the DSLR transfer once the sweep is over
//
// the parts that cannot overlap: the lamp must be on for the shot, the CCD integrates and reads out one
// frame at a time, and the picture is in the camera only after its transfer. Every filter move, the write
// of each frame and the DSLR's transfer are meant to hide behind them. Goal: ratio = capture / floor ≤ 1.05.
//
// Two clocks: "rig" runs the devices on a VirtualClock (the schedule the sequencer makes, host work takes no
// time), "wall" on the steady clock (the devices really wait; rendering, TIFF encoding and fsyncs count).
#include <benchmark/benchmark.h>
#include <spdlog/sinks/null_sink.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>

#include "daemon/sequencer/sequencer.h"
#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"
#include "drivers/rig/rig.h"

namespace {

using namespace mvhsi;
using namespace mvhsi::daemon;
namespace fs = std::filesystem;

constexpr double kLampWarmupS = 0.300, kShutterLagS = 0.080, kShutterS = 0.0167, kTransferS = 1.2;
constexpr double kReadoutS = 0.110;

constexpr const char* kRig = R"(
rig: {name: bench-sweep}
simulation: {renderer: synthetic}
devices:
  dslr: {backend: sim, width: 4288, height: 2848, shutter_s: 0.0167, shutter_lag_ms: 80, transfer_ms: 1200}
  ccd: {backend: sim, width: 1344, height: 1024, bit_depth: 12, readout_ms: 110}
  lctf: {backend: sim, settle_ms: 50}
  lamp: {backend: sim, switching_ms: 300}
)";

// The physical floor of `plan` (see the file comment).
double floorS(const CapturePlan& plan) {
  double sweep = 0;
  for (const CaptureStep& s : plan.steps)
    if (s.kind != StepKind::Dslr) sweep += s.exposure_s + kReadoutS;
  return kLampWarmupS + kShutterLagS + kShutterS + std::max(sweep, kTransferS);
}

void BM_SweepAgainstFloor(benchmark::State& state) {
  const bool wall = state.range(0) == 1;
  state.SetLabel(wall ? "wall clock" : "rig clock");
  const fs::path dir = fs::temp_directory_path() / ("mvhsi-bench-sweep-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  SteadyClock steady;
  VirtualClock virtual_clock;
  Clock& clock = wall ? static_cast<Clock&>(steady) : static_cast<Clock&>(virtual_clock);
  drivers::RigOptions o;
  o.clock = &clock;
  auto rig = *drivers::buildRig(*drivers::parseYaml(kRig, "bench.yaml"), "bench.yaml", ".", o);
  (void)rig->openAll();
  CaptureStore store(dir);
  (void)store.init();
  auto catalogue = *Catalogue::open(store.cataloguePath());
  RigDevices devices;
  devices.dslr = rig->dslr();
  devices.ccd = rig->ccd();
  devices.lctf = rig->lctf();
  devices.lamp = rig->lamp();
  devices.white_target = rig->whiteTarget();
  SequencerConfig config;  // 5 wavelengths (520–600 nm), 0.2 s
  Sequencer sequencer(devices, store, catalogue.get(), config, 0, clock,
                      std::make_shared<spdlog::logger>("b", std::make_shared<spdlog::sinks::null_sink_mt>()));
  double total_s = 0, floor_s = 0;
  int n = 0;
  for (auto _ : state) {
    (void)rig->lamp()->setOutput(false);  // each capture warms the lamp up again
    (void)rig->lamp()->waitSettled(std::chrono::seconds(5));
    auto plan = sequencer.plan(CaptureRequest{});
    if (!plan.ok()) {
      state.SkipWithError(std::string(plan.status().message()).c_str());
      break;
    }
    CaptureControl control;
    const Clock::TimePoint t0 = clock.now();
    CaptureResult r = sequencer.run(*plan, control, [](const ProgressEvent&) {});
    const double s = std::chrono::duration<double>(clock.now() - t0).count();
    if (r.state != CaptureState::Complete) {
      state.SkipWithError(r.error.c_str());
      break;
    }
    state.SetIterationTime(s);
    total_s += s;
    floor_s = floorS(*plan);
    ++n;
    (void)store.deleteCapture(r.id);
  }
  if (n > 0) {
    state.counters["capture_s"] = total_s / n;
    state.counters["floor_s"] = floor_s;
    state.counters["ratio"] = total_s / n / floor_s;
  }
  fs::remove_all(dir);
}
BENCHMARK(BM_SweepAgainstFloor)
    ->Arg(0)
    ->Arg(1)
    ->Iterations(3)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
