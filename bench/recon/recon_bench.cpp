// SPDX-License-Identifier: Apache-2.0
// bench_recon: one full 12 MP (4288×2848) 5-view shot → fused cloud + mesh (goal: < 4 s on 2 cores).
//
// The shot is rendered once at start-up by the sim (scene wound_model — a textured dome with a crater
// filling most of the centre view — clean render: no defocus/blur/diffraction/specular), reconstructed
// with the sim's true rig (working volume 160.3–190 mm: 240 disparities per pair, as with the calibrated
// rig). FullShotVsStereoBM times, alternately in every iteration (so machine load hits both alike):
//   recon     Reconstructor::reconstruct: split, 4 × (rectify, NCC match with sub-pixel and cross-check,
//             triangulate), fusion, speckles, hole filling, normals, mesh — everything;
//   stereobm  the matching stage of a StereoBM pipeline on the same data: 4 × (remap the two views to the
//             same rectified pair, cv::StereoBM::compute with the same window and range) on 8-bit grey.
// ratio = median(recon) / median(stereobm). The rig preparation (ray and remap tables, done once per rig)
// is reported separately (prepare_ms).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "bench/support/alternating.h"
#include "core/recon/reconstructor.h"
#include "core/views/multiview.h"
#include "core/views/rig.h"
#include "sim/dslr_renderer.h"
#include "sim/rig.h"
#include "sim/scene_library.h"
#include "tests/core/support/sim_support.h"

namespace {

using Clock = std::chrono::steady_clock;
using mvhsi::views::View;

double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

struct Shot {
  cv::Mat image;
  mvhsi::views::Rig rig;
};

// The StereoBM baseline's inputs: the 8-bit grey views and, per pair, the remap tables of the reconstructor's
// own rectification.
struct BmPair {
  cv::Mat lx, ly, rx, ry;
  int view = 0;
  int num_disparities = 0;
};

void fullShotVsStereoBm(benchmark::State& state, const Shot& shot,
                        const mvhsi::recon::ReconstructionOptions& options) {
  const auto t0 = Clock::now();
  auto rec = mvhsi::recon::Reconstructor::create(shot.rig, options);
  if (!rec.ok()) {
    state.SkipWithError(std::string(rec.status().message()).c_str());
    return;
  }
  const double prepare_s = seconds(t0, Clock::now());
  const int window = (*rec)->options().window;
  auto mv = mvhsi::views::splitMultiview(shot.image, shot.rig.layout);
  if (!mv.ok()) {
    state.SkipWithError(std::string(mv.status().message()).c_str());
    return;
  }
  std::vector<cv::Mat> grey(5);
  for (int v = 0; v < 5; ++v)
    cv::cvtColor(mv->view[static_cast<size_t>(v)], grey[static_cast<size_t>(v)], cv::COLOR_BGR2GRAY);
  const auto centre = shot.rig.viewCamera(View::kCentre);
  std::vector<BmPair> bm_pairs;
  for (View v : mvhsi::views::kMirrorViews) {
    const auto& r = (*rec)->rectification(v);
    BmPair p;
    cv::Mat lx, ly, rx, ry;
    mvhsi::calib::rectificationMaps(r, centre, shot.rig.viewCamera(v), &lx, &ly, &rx, &ry);
    cv::convertMaps(lx, ly, p.lx, p.ly, CV_16SC2);
    cv::convertMaps(rx, ry, p.rx, p.ry, CV_16SC2);
    p.view = mvhsi::views::viewIndex(v);
    p.num_disparities = r.num_disparities;
    bm_pairs.push_back(p);
  }
  mvhsi::recon::Reconstruction last;
  mvhsi::bench::timeAlternately(
      state, "recon",
      [&] {
        auto r = (*rec)->reconstruct(shot.image);
        if (!r.ok()) {
          state.SkipWithError(std::string(r.status().message()).c_str());
          return false;
        }
        last = *std::move(r);
        benchmark::DoNotOptimize(last.mesh.faces.data());
        return true;
      },
      "stereobm4",
      [&] {
        for (const auto& p : bm_pairs) {
          cv::Mat L, R, D;
          cv::remap(grey[0], L, p.lx, p.ly, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
          cv::remap(grey[static_cast<size_t>(p.view)], R, p.rx, p.ry, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                    0);
          auto bm = cv::StereoBM::create(p.num_disparities, window);
          bm->compute(L, R, D);
          benchmark::DoNotOptimize(D.data);
        }
      });
  if (state.error_occurred()) return;
  state.counters["prepare_ms"] = 1e3 * prepare_s;
  state.counters["threads"] = cv::getNumThreads();
  double rectify = 0, match = 0, refine = 0, tri = 0;
  for (const auto& p : last.pairs)
    rectify += p.rectify_ms, match += p.match_ms, refine += p.refine_ms, tri += p.triangulate_ms;
  state.counters["rectify_ms"] = rectify;
  state.counters["match_ms"] = match;
  state.counters["refine_ms"] = refine;
  state.counters["triangulate_ms"] = tri;
  state.counters["fuse_ms"] = last.fuse_ms;
  state.counters["fill_ms"] = last.fill_ms;
  state.counters["mesh_ms"] = last.mesh_ms;
  state.counters["points"] = last.cloud.validCount();
  state.counters["faces"] = static_cast<double>(last.mesh.faces.size());
  state.counters["disparities"] = bm_pairs.empty() ? 0 : bm_pairs.front().num_disparities;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  const auto clean = mvhsi::testing::cleanParams();
  auto setup = mvhsi::sim::SceneLibrary::builtin().load("wound_model", clean);
  if (!setup.ok()) {
    std::fprintf(stderr, "bench_recon: %s\n", std::string(setup.status().message()).c_str());
    return 1;
  }
  mvhsi::sim::DslrShotOptions o;
  o.shutter_s = setup->params.number("dslr.shutter_s");
  o.aperture_f = setup->params.number("dslr.aperture_f");
  o.iso = setup->params.integer("dslr.iso");
  o.truth = false;
  auto ds = mvhsi::sim::renderDslr(*setup->rig, *setup->shots.front().scene, o);
  if (!ds.ok()) {
    std::fprintf(stderr, "bench_recon: cannot render the shot: %s\n",
                 std::string(ds.status().message()).c_str());
    return 1;
  }
  Shot shot;
  shot.image = ds->image;
  auto rig = mvhsi::testing::rigFromSimTruth(mvhsi::sim::rigTruthJson(*setup->rig), 160.3, 190.0);
  if (!rig.ok()) {
    std::fprintf(stderr, "bench_recon: %s\n", mvhsi::messageOf(rig.status()).c_str());
    return 1;
  }
  shot.rig = std::move(*rig);
  // Default options (slanted-window refinement on) and, for its cost, the fronto-parallel matcher alone.
  const mvhsi::recon::ReconstructionOptions defaults;
  mvhsi::recon::ReconstructionOptions no_refine;
  no_refine.refine.passes = 0;
  for (const auto& [tag, opts] : {std::pair{"", defaults}, std::pair{"/no-refine", no_refine}}) {
    const std::string name =
        fmt::format("FullShotVsStereoBM/wound_model/{}x{}{}", shot.image.cols, shot.image.rows, tag);
    benchmark::RegisterBenchmark(
        name.c_str(), [&shot, opts = opts](benchmark::State& s) { fullShotVsStereoBm(s, shot, opts); })
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond)
        ->Iterations(6);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
