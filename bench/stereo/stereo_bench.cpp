// SPDX-License-Identifier: Apache-2.0
// bench_stereo: speed and accuracy of every StereoMatcher on the same pairs, in one process.
//
// Speed goal: "ncc" on a 1429×1429 pair, 15×15 window, 128 disparities, in ≤ 1.5× the time of
// OpenCV StereoBM with the same window and range. NccVsStereoBM times both alternately in every iteration
// (so machine load hits both alike) and reports ratio = median(ncc) / median(StereoBM). The baseline is
// the bare cv::StereoBM::compute on the 8-bit pair (no conversion to float/NaN), so the ratio is
// conservative; "ncc" includes everything (normalisation, statistics, sub-pixel, cross-check, outputs).
//
// Accuracy: counters on synthetic pairs with exact ground truth (bad pixels > 1 px and > 0.5 px among
// valid estimates, RMS of inliers, density over visible pixels), and on the Middlebury "Aloe" pair shipped
// in Debian's opencv-doc package (integer ground truth, 0 = unknown) when it is installed or
// MVHSI_STEREO_SAMPLES points at a folder with aloeL.jpg, aloeR.jpg and aloeGT.png.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "bench/support/alternating.h"
#include "core/stereo/ncc_matcher.h"
#include "core/stereo/stereo_matcher.h"
#include "tests/core/support/disparity_metrics.h"
#include "tests/core/support/synthetic_pair.h"

namespace {

using namespace mvhsi::stereo;

// The speed pair: a slanted background plane (16…64 px), a smooth paraboloid bump on it (+30 px) and a box
// in front (100 px) whose left side occludes a band — every case a matcher meets, inside 0…127.
std::vector<SyntheticSurface> compositeScene(cv::Size size) {
  const double W = size.width, H = size.height;
  const auto plane = [=](double x, double y) { return 16.0 + 40.0 * x / W + 8.0 * y / H; };
  SyntheticSurface back, bump, box;
  back.disparity = plane;
  back.texture_seed = 11;
  const double cx = 0.3 * W, cy = 0.62 * H, rad = 0.18 * W;
  bump.disparity = [=](double x, double y) {
    const double r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (rad * rad);
    return plane(x, y) + 30.0 * std::max(0.0, 1.0 - r2) + 1e-6;
  };
  bump.covers = [=](double x, double y) { return (x - cx) * (x - cx) + (y - cy) * (y - cy) < rad * rad; };
  bump.texture_seed = 12;
  const cv::Rect2d b(0.62 * W, 0.15 * H, 0.25 * W, 0.3 * H);
  box.disparity = [](double, double) { return 100.0; };
  box.covers = [=](double x, double y) {
    return x >= b.x && x < b.x + b.width && y >= b.y && y < b.y + b.height;
  };
  box.texture_seed = 13;
  return {back, bump, box};
}

struct Pair {
  std::string name;
  cv::Mat left, right, truth, mask;  // truth NaN = unknown; mask = evaluate (visible)
  MatchParams params;
};

Pair syntheticPair(const std::string& name, const std::vector<SyntheticSurface>& scene, cv::Size size,
                   const MatchParams& params, double gain = 1.0, double offset = 0.0) {
  SyntheticSensor sensor;
  sensor.size = size;
  sensor.right_gain = gain;
  sensor.right_offset = offset;
  auto r = renderSyntheticPair(scene, sensor);
  if (!r.ok()) throw std::runtime_error(std::string(r.status().message()));
  return Pair{name, r->left, r->right, r->disparity, r->occluded == 0, params};
}

// Middlebury Aloe from Debian's opencv-doc (optional).
bool loadAloe(Pair& out) {
  std::vector<std::filesystem::path> dirs;
  if (const char* env = std::getenv("MVHSI_STEREO_SAMPLES")) dirs.emplace_back(env);
  dirs.emplace_back("/usr/share/doc/opencv-doc/examples/data");
  for (const auto& d : dirs) {
    if (!std::filesystem::exists(d / "aloeL.jpg") || !std::filesystem::exists(d / "aloeGT.png")) continue;
    out.name = "aloe";
    out.left = cv::imread((d / "aloeL.jpg").string(), cv::IMREAD_GRAYSCALE);
    out.right = cv::imread((d / "aloeR.jpg").string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat gt = cv::imread((d / "aloeGT.png").string(), cv::IMREAD_UNCHANGED);
    if (out.left.empty() || out.right.empty() || gt.empty()) return false;
    gt.convertTo(out.truth, CV_32F);
    out.truth.setTo(std::numeric_limits<float>::quiet_NaN(), gt == 0);
    out.mask = cv::Mat();
    out.params.num_disparities = 272;  // ground truth reaches 211 px, the box of the plant more in places
    out.params.window = 15;
    return true;
  }
  return false;
}

std::unique_ptr<StereoMatcher> makeNamed(const std::string& name) {
  if (name == "ncc-parabola") return std::make_unique<NccMatcher>(NccOptions{SubpixelFit::kParabola});
  if (name == "ncc-equiangular") return std::make_unique<NccMatcher>(NccOptions{SubpixelFit::kEquiangular});
  if (name == "ncc-generic")
    return std::make_unique<NccMatcher>(NccOptions{SubpixelFit::kGaussian, NccKernel::kGeneric});
  if (name == "ncc-avx2")
    return std::make_unique<NccMatcher>(NccOptions{SubpixelFit::kGaussian, NccKernel::kAvx2});
  auto m = makeStereoMatcher(name);
  return m.ok() ? *std::move(m) : nullptr;
}

MatchParams forMatcher(const std::string& name, MatchParams p) {
  if (name == "opencv-sgbm") p.window = 5;  // SGBM's usual block; its smoothness term does the rest
  return p;
}

void reportAccuracy(benchmark::State& state, const Pair& pair, const DisparityMap& d) {
  auto s = compareDisparity(d.disparity, pair.truth, pair.mask);
  if (!s.ok()) {
    state.SkipWithError(std::string(s.status().message()).c_str());
    return;
  }
  state.counters["density"] = s->density;
  state.counters["bad1"] = s->bad_1px;
  state.counters["bad05"] = s->bad_05px;
  state.counters["bad1_or_missing"] = s->bad_1px_or_missing;
  state.counters["rms_in_px"] = s->rms_inlier_px;
  state.counters["rms_px"] = s->rms_px;
  state.counters["bias_px"] = s->mean_error_px;
}

// Time and accuracy of one matcher on one pair.
void runMatcher(benchmark::State& state, const Pair& pair, const std::string& name) {
  auto m = makeNamed(name);
  if (!m || (name == "ncc-avx2" && !nccKernelSupported(NccKernel::kAvx2))) {
    state.SkipWithError("matcher not available on this machine");
    return;
  }
  const MatchParams p = forMatcher(name, pair.params);
  DisparityMap last;
  for (auto _ : state) {
    auto d = m->match(pair.left, pair.right, p);
    if (!d.ok()) {
      state.SkipWithError(std::string(d.status().message()).c_str());
      return;
    }
    last = *std::move(d);
    benchmark::DoNotOptimize(last.disparity.data);
  }
  reportAccuracy(state, pair, last);
  state.counters["Mpix_disp_per_s"] =
      benchmark::Counter(static_cast<double>(pair.left.total()) * p.num_disparities * 1e-6,
                         benchmark::Counter::kIsIterationInvariantRate);
  state.counters["disparities"] = p.num_disparities;
}

// The speed goal: "ncc" vs bare StereoBM, alternating, ratio of medians.
void nccVsStereoBm(benchmark::State& state, const Pair& pair, NccKernel kernel) {
  if (!nccKernelSupported(kernel)) {
    state.SkipWithError("kernel not supported on this CPU");
    return;
  }
  NccMatcher ncc(NccOptions{SubpixelFit::kGaussian, kernel});
  auto bm = cv::StereoBM::create(pair.params.num_disparities, pair.params.window);
  cv::Mat bm_out;
  mvhsi::bench::timeAlternately(
      state, "ncc",
      [&] {
        auto d = ncc.match(pair.left, pair.right, pair.params);
        if (!d.ok()) {
          state.SkipWithError(std::string(d.status().message()).c_str());
          return false;
        }
        benchmark::DoNotOptimize(d->disparity.data);
        return true;
      },
      "stereobm",
      [&] {
        bm->compute(pair.left, pair.right, bm_out);
        benchmark::DoNotOptimize(bm_out.data);
      });
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;

  MatchParams speed;
  speed.num_disparities = 128;
  speed.window = 15;
  MatchParams small;
  small.num_disparities = 64;
  small.window = 15;
  const cv::Size big(1429, 1429), vga(640, 480);
  std::vector<Pair> pairs;
  try {
    pairs.push_back(syntheticPair("composite1429", compositeScene(big), big, speed));
    pairs.push_back(syntheticPair("plane_fronto", planeScene(20.3, 0.0, 0.0), vga, small));
    pairs.push_back(syntheticPair("plane_slanted", planeScene(12.0, 0.05, 0.02), vga, small));
    pairs.push_back(syntheticPair("sinusoid", sinusoidScene(30.0, 4.0, 160.0), vga, small));
    pairs.push_back(syntheticPair("step", stepScene(10.0, 30.0, cv::Rect2d(250, 120, 220, 240)), vga, small));
    pairs.push_back(syntheticPair("gain_offset", planeScene(12.0, 0.05, 0.02), vga, small, 0.6, 40.0));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_stereo: cannot render the pairs: %s\n", e.what());
    return 1;
  }
  Pair aloe;
  const bool have_aloe = loadAloe(aloe);
  if (have_aloe) pairs.push_back(aloe);

  const Pair& composite = pairs.front();
  // The goal is the first (the kernel this CPU selects); the others show what older CPUs would see.
  const std::pair<const char*, NccKernel> kernels[] = {
      {"auto", NccKernel::kAuto}, {"avx2", NccKernel::kAvx2}, {"generic", NccKernel::kGeneric}};
  for (const auto& [kname, kernel] : kernels) {
    benchmark::RegisterBenchmark(
        (std::string("NccVsStereoBM/composite1429/w15/d128/") + kname).c_str(),
        [&composite, kernel = kernel](benchmark::State& s) { nccVsStereoBm(s, composite, kernel); })
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond)
        ->MinTime(kernel == NccKernel::kAuto ? 5.0 : 2.0);
  }
  const std::vector<std::string> all = {"ncc", "opencv-bm", "opencv-sgbm"};
  for (const std::string m : {"ncc", "ncc-avx2", "ncc-generic", "opencv-bm", "opencv-sgbm"}) {
    benchmark::RegisterBenchmark(("Match/composite1429/" + m).c_str(),
                                 [&, m](benchmark::State& s) { runMatcher(s, composite, m); })
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond)
        ->MinTime(1.0);
  }
  for (std::size_t i = 1; i < pairs.size(); ++i) {
    std::vector<std::string> names = all;
    if (pairs[i].name == "plane_slanted" || pairs[i].name == "sinusoid") {
      names.insert(names.begin() + 1, {"ncc-parabola", "ncc-equiangular"});
    }
    for (const std::string& m : names) {
      const Pair& p = pairs[i];
      benchmark::RegisterBenchmark(("Match/" + p.name + "/" + m).c_str(),
                                   [&p, m](benchmark::State& s) { runMatcher(s, p, m); })
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond)
          ->Iterations(have_aloe && p.name == "aloe" ? 3 : 5);
    }
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
