// SPDX-License-Identifier: Apache-2.0
#include "protocol_report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "core/oximetry/render.h"
#include "core/oximetry/vertex_kinetics.h"

namespace mvhsi::ctl {
namespace {

using nlohmann::json;

// Baseline 0–60 s, occlusion 60–180 s, reperfusion 180–420 s; a capture every 20 s, its sweep's middle 2 s
// after its start.
constexpr double kCadence = 20, kSweepMiddle = 2;

// StO2 (fraction) of the vertex at grid column i at time t: a baseline of 0.6 + 0.01 i, falling by 0.2 during
// the occlusion, overshooting by 0.1 at 220 s, back by 300 s.
double sto2(double t, int i) {
  const double b = 0.6 + 0.01 * i;
  if (t < 60) return b;
  if (t < 180) return b - 0.2 * (t - 60) / 120;
  if (t < 220) return b - 0.2 + 0.3 * (t - 180) / 40;
  return std::max(b, b + 0.1 - 0.1 * (t - 220) / 80);
}

std::string captureId(int k) { return "cap-" + std::to_string(k); }
double captureTime(int k) { return kCadence * k + kSweepMiddle; }

std::vector<json> documents(bool with_surfaces) {
  std::vector<json> d;
  uint64_t seq = 0;
  auto add = [&](const std::string& name, json body) {
    d.push_back({{"run_id", "run-1"}, {"name", name}, {"seq", ++seq}, {"time_s", 0.0}, {"doc", body}});
  };
  add("start", {{"protocol", {{"name", "occlusion"}}}, {"subject_id", "s1"}});
  const std::vector<std::tuple<std::string, double, double>> stages = {
      {"baseline", 0, 60}, {"occlusion", 60, 120}, {"reperfusion", 180, 240}};
  for (const auto& [name, start, length] : stages) {
    add("stage", {{"phase", "start"},
                  {"stage", name},
                  {"protocol_time_s", start},
                  {"resumable", name != "occlusion"}});
    for (double t = start; t < start + length - 1e-9; t += kCadence) {
      const int k = int(std::lround(t / kCadence));
      add("event", {{"capture_id", captureId(k)}, {"sweep_middle_offset_s", kSweepMiddle}});
      const uint64_t event_seq = seq;
      json surface = with_surfaces ? json{{"vertices", 100}} : json(nullptr);
      add("event_update", {{"event_seq", event_seq},
                           {"capture_id", captureId(k)},
                           {"protocol_time_s", t},
                           {"rois", {{"tissue", {{"sto2_mean", sto2(captureTime(k), 5)}}}}},
                           {"surface", surface}});
    }
    add("stage", {{"phase", "end"}, {"stage", name}, {"active_s", length}});
  }
  add("stop", {{"exit_status", "completed"}});
  return d;
}

// A 10 × 10 vertex patch on the centre-view grid (step 4 px), a dome 50 mm away; capture k's StO2 per column.
CaptureSurface surface(int k) {
  CaptureSurface s;
  for (int j = 0; j < 10; ++j)
    for (int i = 0; i < 10; ++i) {
      const float x = float(i) - 4.5f, y = float(j) - 4.5f;
      s.vertices_mm.emplace_back(x, y, 50.f - std::sqrt(std::max(0.f, 40.f - x * x - y * y)));
      s.keys.push_back(oximetry::vertexKey(uint32_t(100 + 4 * i), uint32_t(200 + 4 * j)));
      s.sto2.push_back(float(sto2(captureTime(k), i)));
    }
  for (int j = 0; j + 1 < 10; ++j)
    for (int i = 0; i + 1 < 10; ++i) {
      const int a = j * 10 + i;
      s.faces.emplace_back(a, a + 10, a + 1);
      s.faces.emplace_back(a + 1, a + 10, a + 11);
    }
  return s;
}

SurfaceMap surfaces() {
  SurfaceMap m;
  for (int k = 0; k < 21; ++k) m[captureId(k)] = surface(k);
  return m;
}

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

TEST(ProtocolReportTest, SnapshotsAreTheLastBaselineLastOcclusionAndPeakCaptures) {
  const SurfacePlan plan = runSurfacePlan(documents(true));
  ASSERT_EQ(plan.captures.size(), 21u);
  ASSERT_EQ(plan.snapshots.size(), 3u);
  EXPECT_EQ(plan.snapshots[0].capture.capture_id, "cap-2");   // 42 s
  EXPECT_EQ(plan.snapshots[1].capture.capture_id, "cap-8");   // 162 s
  EXPECT_EQ(plan.snapshots[2].capture.capture_id, "cap-11");  // 222 s, the tissue's peak
  EXPECT_DOUBLE_EQ(plan.snapshots[2].capture.t_s, 222);
}

TEST(ProtocolReportTest, ReportWithSurfacesEmbedsThreeSnapshotsAndVertexKinetics) {
  const RunReport r = buildRunReport(documents(true), surfaces());
  // The page embeds the three snapshots as data: URIs, captioned with capture and protocol time.
  EXPECT_EQ(count(r.html, "<img alt=\""), 4);  // and the per-vertex desaturation
  EXPECT_EQ(count(r.html, "src=\"data:image/png;base64,"), 4);
  EXPECT_EQ(r.html.find("src=\"http"), std::string::npos);
  EXPECT_NE(r.html.find("Baseline — capture cap-2, 42.0 s protocol time"), std::string::npos);
  EXPECT_NE(r.html.find("Peak hyperaemia — capture cap-11, 222.0 s protocol time"), std::string::npos);
  ASSERT_EQ(r.pngs.size(), 4u);
  EXPECT_EQ(r.pngs[1].first, "snapshot_end_of_occlusion.png");
  EXPECT_EQ(r.pngs[3].first, "snapshot_desaturation.png");
  for (const auto& [name, bytes] : r.pngs) {
    const cv::Mat img = cv::imdecode(std::vector<uchar>(bytes.begin(), bytes.end()), cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << name;
    EXPECT_GT(img.cols, 720);  // the picture and its colour bar
  }
  // The baseline snapshot shows baseline colours (StO2 0.6–0.69), the occlusion's end lower ones: compare
  // the picture's centre with viridis, allowing for the shading.
  auto centre = [&](size_t i) {
    const std::string& b = r.pngs[i].second;
    const cv::Mat img = cv::imdecode(std::vector<uchar>(b.begin(), b.end()), cv::IMREAD_COLOR);
    return img.at<cv::Vec3b>(img.rows - 270, 360);
  };
  EXPECT_GT(centre(0)[1], centre(1)[1]);
  // Every vertex fell by 0.17 (the last occlusion capture, 162 s): 17 points, 0.425 of the 0–40 scale.
  const cv::Vec3b depth = centre(3), expected = oximetry::sto2Colour(0.425f);
  const double shade = double(depth[1]) / expected[1];
  EXPECT_GT(shade, 0.3);
  for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(depth[ch], shade * expected[ch], 3) << ch;
  // kinetics.json's vertices section: every vertex has kinetics; baselines 60–69 %, median 64.5 %.
  const json& v = r.kinetics["vertices"];
  EXPECT_EQ(v["count"], 100);
  EXPECT_EQ(v["captures"], 21);
  EXPECT_NEAR(v["baseline_sto2_pct"]["median"].get<double>(), 64.5, 1e-3);
  EXPECT_NEAR(v["baseline_sto2_pct"]["iqr"].get<double>(), 5, 1e-3);                   // 62 % to 67 %
  EXPECT_NEAR(v["overshoot_pct"]["median"].get<double>(), 10 * (1 - 2.0 / 80), 1e-3);  // the 222 s sample
  EXPECT_EQ(v["reference_capture"], "cap-2");
  // vertex_kinetics.ply: the reference mesh with the figures per vertex.
  ASSERT_TRUE(r.vertex_kinetics);
  EXPECT_EQ(r.vertex_kinetics->vertexCount(), 100u);
  EXPECT_EQ(r.vertex_kinetics->faces.size(), 162u);
  const io::PlyProperty* base = r.vertex_kinetics->property("baseline_sto2_pct");
  ASSERT_NE(base, nullptr);
  EXPECT_NEAR(base->values[3], 63, 1e-3);  // column 3
  EXPECT_NE(r.vertex_kinetics->property("time_to_95pct_recovery_s"), nullptr);
  EXPECT_EQ(r.vertex_kinetics->property("u_px")->values[3], 112);
  EXPECT_TRUE(io::validatePly(*r.vertex_kinetics).ok());
}

TEST(ProtocolReportTest, VertexMissingFromMostCapturesHasNoKinetics) {
  SurfaceMap m = surfaces();
  for (int k = 0; k < 15; ++k) m[captureId(k)].sto2[0] = std::numeric_limits<float>::quiet_NaN();
  const RunReport r = buildRunReport(documents(true), m);
  EXPECT_EQ(r.kinetics["vertices"]["count"], 99);  // 6 of 21 values: under half
  EXPECT_TRUE(std::isnan(r.vertex_kinetics->property("baseline_sto2_pct")->values[0]));
}

TEST(ProtocolReportTest, RunWithoutSurfacesSaysSoInOneLine) {
  const RunReport r = buildRunReport(documents(false));
  EXPECT_NE(r.html.find("No capture of this run was reconstructed in 3-D"), std::string::npos);
  EXPECT_EQ(r.html.find("data:image/png"), std::string::npos);
  EXPECT_TRUE(r.kinetics["vertices"].is_null());
  EXPECT_TRUE(r.pngs.empty());
  EXPECT_FALSE(r.vertex_kinetics);
  EXPECT_TRUE(r.kinetics["rois"]["tissue"]["baseline_sto2_pct"].is_number());  // the ROI part as before
}

// A damaged run (its start and stop documents lost) still gets a report of what is there.
TEST(ProtocolReportTest, DocumentsWithoutStartOrStopStillMakeAReport) {
  std::vector<json> d = documents(false);
  std::erase_if(d, [](const json& doc) { return doc["name"] == "start" || doc["name"] == "stop"; });
  const RunReport r = buildRunReport(d);
  EXPECT_TRUE(r.kinetics["rois"]["tissue"]["baseline_sto2_pct"].is_number());
  EXPECT_NE(r.html.find("running"), std::string::npos);  // no stop document: no exit status yet
}

TEST(ProtocolReportTest, SurfaceWithoutCentreViewPixelsIsRefused) {
  io::PlyData ply;
  ply.positions = {{0, 0, 50}};
  ply.properties.push_back({"sto2", {0.5f}});
  EXPECT_EQ(captureSurface(ply, true).status().code(), absl::StatusCode::kInvalidArgument);
  ply.properties.push_back({"u_px", {10}, io::PlyType::kUInt16});
  ply.properties.push_back({"v_px", {20}, io::PlyType::kUInt16});
  const auto s = captureSurface(ply, false);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->keys[0], oximetry::vertexKey(10, 20));
  EXPECT_TRUE(s->vertices_mm.empty());
}

}  // namespace
}  // namespace mvhsi::ctl
