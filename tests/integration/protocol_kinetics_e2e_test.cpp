// SPDX-License-Identifier: Apache-2.0
// The occlusion protocol's kinetics through real processing: the real mvhsid on the simulated rig with the
// physically based renderer and the finger_occlusion scene, the real `mvhsi fuse` on every cube-only capture,
// `mvhsictl protocol run` and `protocol report`; kinetics.json against the scene's own StO2 course
// (sim/spectral_model.h) sampled at each capture's scene time and sampled densely.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>

#include "core/capture/manifest.h"
#include "core/oximetry/kinetics.h"
#include "sim/spectral_model.h"
#include "tests/integration/mvhsid_test.h"

namespace mvhsi::testing {
namespace {

using nlohmann::json;
using oximetry::OcclusionKinetics;
using oximetry::OcclusionPhases;
using oximetry::StO2Sample;

constexpr double kCadenceS = 10;
// A cube-only capture (5 bands × (settle 50 ms + exposure 0.2 s + readout 110 ms) + the lamp's 300 ms) is
// ~2.1 s of rig time plus ~0.25 s of rendering per capture on this CCD; at 2× a 10 s cadence leaves 5 s of
// wall time, room for the renderer's first-capture warm-up and a machine loaded by the suite's other tests
// (at 3× one slot was missed beside the 100-client load test). The 420 s protocol then takes ~210 s of wall
// time.
constexpr double kTimeScale = 2;

// The CCD is a quarter of the full 1344×1024 in each dimension with 4× the pixel pitch (the same field of
// view): at full size a cube-only capture renders for ~7 s of wall time, so the cadence would be kept only
// near real time (over 7 minutes for one protocol). StO2 is a per-pixel quantity; the fingers still cover
// ~40 000 tissue pixels, so the region means are as good.
std::string rigConfig() {
  return fmt::format(R"(
rig: {{name: kinetics-rig}}
time: {{scale: {}}}
simulation:
  renderer: rig
  renderer_params: {{ccd.width: 336, ccd.height: 256, ccd.pixel_pitch_mm: 0.0258}}
  seed: 5
  scene: finger_occlusion
devices:
  dslr: {{backend: sim}}
  ccd: {{backend: sim, width: 336, height: 256, bit_depth: 12, readout_ms: 110, sensor_temperature_c: -30}}
  lctf: {{backend: sim, min_nm: 400, max_nm: 720, fwhm_nm: 7, settle_ms: 50}}
  lamp: {{backend: sim, colour_temperature_k: 3200, switching_ms: 300}}
  ol490: {{backend: sim}}
  trigger: {{backend: sim}}
sequencer: {{wavelengths_nm: [520, 540, 560, 576, 600], exposure_s: 0.2, mode: lctf}}
storage: {{reserve_mb: 1}}
processing:
  command: ["{}", "fuse", "{{capture_dir}}", "--out", "{{out_dir}}", "--progress", "json"]
  timeout_s: 120
)",
                     kTimeScale, MVHSI_PATH);
}

// daemon/protocols/occlusion.yaml's stages and timing, every capture cube-only, no suspenders (their probe
// frames would only cost time here; tests/daemon/protocol covers them).
constexpr const char* kProtocol = R"(schema: mvhsi.protocol/1
name: occlusion-cube
defaults: {wavelengths_nm: [520, 540, 560, 576, 600], exposure_s: 0.2, mode: lctf, content: cube}
simulation: {scene: finger_occlusion}
stages:
  - {name: references, kind: reference, prompt: Place the white tile.}
  - {name: baseline, duration_s: 60, cadence_s: 10, prompt: Fingers in the field.}
  - {name: occlusion, duration_s: 120, cadence_s: 10, resumable: false, prompt: Inflate the cuff.}
  - {name: reperfusion, duration_s: 240, cadence_s: 10, resumable: false, prompt: Release the cuff.}
)";

// One subject capture: when it was planned and taken, the scene's time at its start, how long after its start
// the middle of its spectral sweep came (the time its StO2 stands for, and the report's time axis: the cube
// is not taken at one instant, five bands over ~2 s while StO2 rises ~5 %/s just after the release),
// measured StO2 and the truth at the sweep's middle (%), and the truth's range over the band exposures.
struct Capture {
  std::string stage;
  double planned_s = 0, protocol_s = 0, late_s = 0, scene_s = 0, mid_s = 0, duration_s = 0, measured_pct = 0;
  double truth_pct = 0;
  double t() const { return protocol_s + mid_s; }  // on the report's axis
  double sweep_lo_pct = 0, sweep_hi_pct = 0;
  double error() const { return measured_pct - truth_pct; }
  // How far the measurement lies outside what the scene showed during the sweep.
  double sweepError() const {
    return std::max({0.0, sweep_lo_pct - measured_pct, measured_pct - sweep_hi_pct});
  }
};

// Seconds from `from` to `to`, two manifest timestamps on the daemon's (scaled) clock.
double secondsBetween(const std::string& from, const std::string& to) {
  const auto a = capture::parseUtc(from), b = capture::parseUtc(to);
  EXPECT_TRUE(a && b) << from << " " << to;
  return a && b ? std::chrono::duration<double>(*b - *a).count() : NAN;
}

// The truth's range over every band's exposure (the manifest's captured_at starts it), on the scene's clock.
void sweepRange(Capture& c, const json& manifest, const sim::OcclusionCourse& course) {
  c.sweep_lo_pct = c.sweep_hi_pct = c.truth_pct;
  for (const json& b : manifest["bands"]) {
    const double begin = secondsBetween(manifest["started_at"], b["captured_at"]);
    for (double t : {begin, begin + b["exposure_s"].get<double>()}) {
      const double s = 100 * course.sto2(c.scene_s + t);
      c.sweep_lo_pct = std::min(c.sweep_lo_pct, s);
      c.sweep_hi_pct = std::max(c.sweep_hi_pct, s);
    }
  }
}

// The subject captures' events joined with their processing updates (ROI "tissue").
std::vector<Capture> subjectCaptures(const std::vector<json>& docs, const sim::OcclusionCourse& course,
                                     const fs::path& data) {
  std::map<int, json> updates;
  for (const json& d : docs)
    if (d["name"] == "event_update") updates[d["doc"]["event_seq"].get<int>()] = d["doc"];
  std::vector<Capture> out;
  for (const json& d : docs) {
    if (d["name"] != "event" || d["doc"].value("kind", "subject") == "reference") continue;
    const json& e = d["doc"];
    Capture c{e["stage"].get<std::string>(), e["planned_stage_time_s"].get<double>(),
              e["protocol_time_s"].get<double>(), e["late_s"].get<double>(), e["scene_time_s"].get<double>()};
    c.planned_s += c.protocol_s - e["stage_time_s"].get<double>();  // onto the protocol axis
    const auto u = updates.find(d["seq"].get<int>());
    c.measured_pct = u == updates.end() ? NAN : 100 * u->second["rois"]["tissue"]["sto2_mean"].get<double>();
    c.mid_s = e.value("sweep_middle_offset_s", NAN);
    c.duration_s = e.value("duration_s", NAN);
    c.truth_pct = 100 * course.sto2(c.scene_s + c.mid_s);
    const fs::path manifest = data / "captures" / e["capture_id"].get<std::string>() / "manifest.json";
    sweepRange(c, json::parse(slurp(manifest)), course);
    out.push_back(c);
  }
  return out;
}

std::vector<StO2Sample> samples(const std::vector<Capture>& cs, bool truth) {
  std::vector<StO2Sample> out;
  for (const Capture& c : cs) out.push_back({c.t(), truth ? c.truth_pct : c.measured_pct});
  return out;
}

// The least-squares slope (%/min) over `s`, and what an error of at most `e` pp on each sample can change it
// by: |Σ(t−t̄)e_i| / Σ(t−t̄)² ≤ e·Σ|t−t̄| / Σ(t−t̄)².
std::pair<double, double> slopeAndBound(const std::vector<StO2Sample>& s, double e) {
  double mt = 0, my = 0;
  for (const auto& x : s) mt += x.t_s / double(s.size()), my += x.sto2_pct / double(s.size());
  double num = 0, den = 0, abs_dev = 0;
  for (const auto& x : s) {
    num += (x.t_s - mt) * (x.sto2_pct - my);
    den += (x.t_s - mt) * (x.t_s - mt);
    abs_dev += std::abs(x.t_s - mt);
  }
  return {60 * num / den, 60 * e * abs_dev / den};
}

std::vector<StO2Sample> denseTruth(const sim::OcclusionCourse& course, double end_s) {
  std::vector<StO2Sample> out;
  for (double t = 0; t <= end_s; t += 0.05) out.push_back({t, 100 * course.sto2(t)});
  return out;
}

double get(const json& k, const char* key) {
  return k.contains(key) && k[key].is_number() ? k[key].get<double>() : NAN;
}

class ProtocolKineticsE2eTest : public MvhsidTest {
 protected:
  ProtocolKineticsE2eTest() : MvhsidTest("mvhsi-kinetics-e2e-") {}
};

TEST_F(ProtocolKineticsE2eTest, OcclusionKineticsMatchTheScenesTimeCourseThroughRealProcessing) {
  ASSERT_TRUE(writeFileAtomic(dir_ / "occlusion-cube.yaml", kProtocol).ok());
  startDaemonWith(rigConfig());
  const auto t0 = std::chrono::steady_clock::now();
  Result r = run(ctl({"--json", "protocol", "run", (dir_ / "occlusion-cube.yaml").string(), "--subject",
                      "SIM-1", "--ack-all"}),
                 dir_, std::chrono::seconds(360));
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.code, 0) << r.err << r.out.substr(0, 4000);
  const auto docs = jsonLines(r.out);
  ASSERT_EQ(docs.back()["doc"]["exit_status"], "success");
  const std::string id = docs.front()["run_id"];
  Result report = mvhsictl({"protocol", "report", id, "--out", (dir_ / "report").string()});
  ASSERT_EQ(report.code, 0) << report.err;
  const json kinetics = json::parse(slurp(dir_ / "report" / "kinetics.json"));

  // The scene's truth: the scene file's defaults are OcclusionProtocol's (docs/sim-rig.md §7).
  const sim::OcclusionCourse course{sim::OcclusionProtocol{}};
  const std::vector<Capture> caps = subjectCaptures(docs, course, data_);
  ASSERT_EQ(caps.size(), 6u + 12u + 24u) << "every slot of the cadence is taken";
  std::printf(
      "stage        planned_s  actual_s  late_s  scene_s  mid_s  measured  truth  error  sweep truth  "
      "outside (StO2 %%)\n");
  double max_err = 0, max_sweep_err = 0, max_late = 0, max_axis = 0;
  std::map<std::string, double> stage_err;  // max |e_i| per stage
  for (const Capture& c : caps) {
    std::printf("%-12s %9.1f %9.2f %7.2f %8.2f %6.2f %9.2f %6.2f %+6.2f  %5.2f–%5.2f %6.2f\n",
                c.stage.c_str(), c.planned_s, c.protocol_s, c.late_s, c.scene_s, c.mid_s, c.measured_pct,
                c.truth_pct, c.error(), c.sweep_lo_pct, c.sweep_hi_pct, c.sweepError());
    ASSERT_TRUE(std::isfinite(c.measured_pct)) << "capture at " << c.protocol_s << " s was not processed";
    // The sweep's middle lies inside the capture, after at least half a band's exposure.
    EXPECT_GT(c.mid_s, 0.1) << "capture at " << c.protocol_s << " s";
    EXPECT_LT(c.mid_s, c.duration_s) << "capture at " << c.protocol_s << " s";
    max_err = std::max(max_err, std::abs(c.error()));
    stage_err[c.stage] = std::max(stage_err[c.stage], std::abs(c.error()));
    max_sweep_err = std::max(max_sweep_err, c.sweepError());
    max_late = std::max(max_late, c.late_s);
    max_axis = std::max(max_axis, std::abs(c.scene_s - c.protocol_s));
  }
  std::printf(
      "max |error| %.2f pp (baseline %.2f, occlusion %.2f, reperfusion %.2f); outside the sweep's "
      "truth %.2f pp; max late %.2f s; max |scene − protocol time| %.3f s; wall %.1f s at %gx\n",
      max_err, stage_err["baseline"], stage_err["occlusion"], stage_err["reperfusion"], max_sweep_err,
      max_late, max_axis, wall_s, kTimeScale);
  // The scene's clock and the protocol's run together (both hold during prompts), so the continuous truth
  // can be compared on the protocol axis; an offset would eat into the one-cadence timing tolerance.
  EXPECT_LT(max_axis, 0.1 * kCadenceS);

  // Per-capture accuracy: docs/oximetry.md §9.7, skin outside the calibration prior rendered with Monte
  // Carlo, LCTF 7 nm, the default conditioned curve: patch-median RMSE 2.25 pp against a goal of ≤ 3 pp.
  // A region mean of ~40 000 pixels has no noise left, so what remains is that bias: ≤ 3 pp from what the
  // scene showed while the bands were taken (against the start time alone the first capture after the
  // release errs by the sweep's ~9 pp rise).
  EXPECT_LE(max_sweep_err, 3.0) << "the oximetry regressed on the finger skin";

  const json& measured = kinetics["rois"]["tissue"];
  ASSERT_EQ(measured["series"].size(), caps.size());
  const OcclusionPhases ph{get(kinetics["phases"], "occlusion_start_s"),
                           get(kinetics["phases"], "release_s")};
  EXPECT_NEAR(ph.occlusion_start_s, 60, 0.5);
  EXPECT_NEAR(ph.release_s, 180, 0.5);
  const json at_samples = oximetry::toJson(oximetry::occlusionKinetics(samples(caps, true), ph));
  const json continuous = oximetry::toJson(
      oximetry::occlusionKinetics(denseTruth(course, caps.back().t()), OcclusionPhases{60, 180}));

  // Levels: a min, max or mean over a phase's samples moves by at most the largest |e_i| among them; the
  // overshoot (peak − baseline) by the sum of the two. Times: sampling every cadence places an extreme or a
  // crossing within one cadence of the continuous truth's.
  const double eb = stage_err["baseline"], eo = stage_err["occlusion"], er = stage_err["reperfusion"];
  const std::vector<std::pair<const char*, double>> levels = {
      {"baseline_sto2_pct", eb}, {"nadir_sto2_pct", eo}, {"peak_sto2_pct", er}, {"overshoot_pct", eb + er}};
  const std::vector<const char*> times = {"time_to_nadir_s", "time_to_peak_s", "time_to_50pct_recovery_s",
                                          "time_to_95pct_recovery_s"};
  std::printf("%-32s %9s %10s %10s %9s\n", "kinetics (ROI tissue)", "measured", "truth@cap", "truth",
              "tolerance");
  for (const auto& [key, tol] : levels) {
    std::printf("%-32s %9.2f %10.2f %10.2f %9.2f\n", key, get(measured, key), get(at_samples, key),
                get(continuous, key), tol);
    EXPECT_NEAR(get(measured, key), get(at_samples, key), tol) << key;
  }
  for (const char* key : times) {
    std::printf("%-32s %9.2f %10.2f %10.2f %9.2f\n", key, get(measured, key), get(at_samples, key),
                get(continuous, key), kCadenceS);
    EXPECT_NEAR(get(measured, key), get(continuous, key), kCadenceS) << key;
  }

  // Slopes: the least-squares slope of measured = truth + e over the same samples differs from the truth's
  // by the slope of e, bounded by max|e_i| over those samples (slopeAndBound).
  auto slopeCheck = [&](const char* key, const std::vector<Capture>& over) {
    double e = 0;
    for (const Capture& c : over) e = std::max(e, std::abs(c.error()));
    const auto [truth, bound] = slopeAndBound(samples(over, true), e);
    std::printf("%-32s %9.2f %10.2f %10.2f %9.2f\n", key, get(measured, key), truth, get(continuous, key),
                bound);
    EXPECT_NEAR(get(measured, key), truth, bound) << key;
  };
  std::vector<Capture> occl, rise;
  for (const Capture& c : caps)
    if (c.t() >= ph.occlusion_start_s && c.t() < ph.release_s) occl.push_back(c);
  const double nadir_t = ph.occlusion_start_s + get(measured, "time_to_nadir_s");
  const double peak_t = ph.release_s + get(measured, "time_to_peak_s");
  // kinetics.h: from the nadir to the peak, the samples it fitted. The times printed in the documents are
  // rounded, so a sample is matched to the nadir and the peak within 0.05 s (captures are 10 s apart).
  for (const Capture& c : caps)
    if (std::abs(c.t() - nadir_t) < 0.05 || (c.t() >= ph.release_s && c.t() <= peak_t + 0.05))
      rise.push_back(c);
  slopeCheck("desaturation_slope_pct_per_min", occl);
  slopeCheck("reperfusion_slope_pct_per_min", rise);
  for (const char* key : {"ischaemic_area_pct_s", "hyperaemic_area_pct_s"})
    std::printf("%-32s %9.1f %10.1f %10.1f %9s\n", key, get(measured, key), get(at_samples, key),
                get(continuous, key), "-");
}

}  // namespace
}  // namespace mvhsi::testing
