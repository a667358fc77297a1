// SPDX-License-Identifier: Apache-2.0
// `report_3d_timing SURFACE.ply N OUT_DIR`: the run report's 3-D part as `mvhsictl protocol report` builds
// it, on N copies of one fused surface (e.g. the demo's processed/surface_oximetry.ply) whose StO2 follows an
// occlusion course over a 10 s cadence. Prints the time to reduce the surfaces, to build the report, and the
// sizes of what it writes (downloads excluded: they are the daemon's and the network's).
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "protocol_report.h"

namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); }

// A change of StO2 (fraction) at protocol time t: −0.2 over the 60–180 s occlusion, +0.1 at 220 s.
double change(double t) {
  if (t < 60) return 0;
  if (t < 180) return -0.2 * (t - 60) / 120;
  if (t < 220) return -0.2 + 0.3 * (t - 180) / 40;
  return std::max(0.0, 0.1 - 0.1 * (t - 220) / 80);
}

std::vector<json> documents(int n) {
  std::vector<json> d;
  uint64_t seq = 0;
  auto add = [&](const std::string& name, json body) {
    d.push_back({{"run_id", "timing"}, {"name", name}, {"seq", ++seq}, {"time_s", 0.0}, {"doc", body}});
  };
  add("start", {{"protocol", {{"name", "occlusion"}}}});
  add("stage", {{"phase", "start"}, {"stage", "occlusion"}, {"protocol_time_s", 60.0}, {"resumable", false}});
  add("stage", {{"phase", "end"}, {"stage", "occlusion"}, {"active_s", 120.0}});
  for (int k = 0; k < n; ++k)
    add("event_update", {{"capture_id", "cap-" + std::to_string(k)},
                         {"protocol_time_s", 10.0 * k * 42 / n},
                         {"rois", {{"tissue", {{"sto2_mean", 0.6 + change(10.0 * k * 42 / n)}}}}},
                         {"surface", {{"vertices", 1}}}});
  add("stop", {{"exit_status", "completed"}});
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: report_3d_timing SURFACE.ply N OUT_DIR\n";
    return 2;
  }
  const int n = std::stoi(argv[2]);
  const std::filesystem::path out = argv[3];
  const std::vector<json> docs = documents(n);
  const mvhsi::ctl::SurfacePlan plan = mvhsi::ctl::runSurfacePlan(docs);
  auto t0 = Clock::now();
  auto ply = mvhsi::io::readPly(argv[1]);
  if (!ply.ok()) {
    std::cerr << ply.status().message() << "\n";
    return 1;
  }
  const double read_s = seconds(t0);
  t0 = Clock::now();
  mvhsi::ctl::SurfaceMap surfaces;
  for (const auto& c : plan.captures) {
    bool keep = false;
    for (const auto& s : plan.snapshots) keep = keep || s.capture.capture_id == c.capture_id;
    auto s = mvhsi::ctl::captureSurface(*ply, keep);
    if (!s.ok()) {
      std::cerr << s.status().message() << "\n";
      return 1;
    }
    for (float& x : s->sto2) x = float(x + change(c.t_s));
    surfaces.emplace(c.capture_id, *std::move(s));
  }
  const double reduce_s = seconds(t0);
  t0 = Clock::now();
  const mvhsi::ctl::RunReport r = mvhsi::ctl::buildRunReport(docs, surfaces);
  const double build_s = seconds(t0);
  std::filesystem::create_directories(out);
  std::ofstream(out / "index.html") << r.html;
  std::ofstream(out / "kinetics.json") << r.kinetics.dump(2);
  for (const auto& [name, png] : r.pngs) std::ofstream(out / name, std::ios::binary) << png;
  if (r.vertex_kinetics) (void)mvhsi::io::writePly(out / "vertex_kinetics.ply", *r.vertex_kinetics);
  std::cout << "vertices per surface " << ply->vertexCount() << ", surfaces " << n << "\n"
            << "read one PLY " << read_s << " s; reduce " << n << " surfaces " << reduce_s << " s; "
            << "buildRunReport " << build_s << " s\n"
            << "vertices with kinetics " << r.kinetics["vertices"]["count"] << "\n";
  for (const auto& [name, png] : r.pngs) std::cout << name << " " << png.size() << " bytes\n";
  std::cout << "index.html " << r.html.size() << " bytes\n";
  return 0;
}
