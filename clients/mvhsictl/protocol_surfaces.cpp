// SPDX-License-Identifier: Apache-2.0
#include "protocol_surfaces.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "core/oximetry/surface_snapshot.h"
#include "core/oximetry/vertex_kinetics.h"
#include "html.h"

namespace mvhsi::ctl {

namespace {

using nlohmann::json;

std::string base64(const std::string& in) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  for (size_t i = 0; i < in.size(); i += 3) {
    const uint32_t n = uint32_t(uint8_t(in[i])) << 16 |
                       (i + 1 < in.size() ? uint32_t(uint8_t(in[i + 1])) << 8 : 0) |
                       (i + 2 < in.size() ? uint32_t(uint8_t(in[i + 2])) : 0);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < in.size() ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < in.size() ? kAlphabet[n & 63] : '=';
  }
  return out;
}

// A vertex needs a value in at least half of the run's surfaces (and two) to have kinetics: fewer would
// leave most figures empty or resting on one capture of a vertex at the mesh's ragged edge.
int minSamples(size_t surfaces) { return std::max(2, int((surfaces + 1) / 2)); }

// The kinetics of each of `ref`'s vertices (nullptr where a vertex has none).
std::vector<const oximetry::OcclusionKinetics*> kineticsOf(const CaptureSurface& ref,
                                                           const oximetry::VertexKinetics& k) {
  std::vector<const oximetry::OcclusionKinetics*> of(ref.keys.size(), nullptr);
  for (size_t i = 0; i < ref.keys.size(); ++i) {
    const auto it = std::lower_bound(k.keys.begin(), k.keys.end(), ref.keys[i]);
    if (it != k.keys.end() && *it == ref.keys[i]) of[i] = &k.kinetics[size_t(it - k.keys.begin())];
  }
  return of;
}

// The reference mesh with the figures of its vertices that have kinetics (NaN elsewhere), units in the
// property names, and the vertex identity (u_px, v_px).
io::PlyData kineticsPly(const CaptureSurface& ref, const oximetry::VertexKinetics& k) {
  io::PlyData ply;
  ply.positions = ref.vertices_mm;
  ply.faces = ref.faces;
  const size_t n = ref.keys.size();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto of = kineticsOf(ref, k);
  std::vector<float> samples(n, 0.f), u(n), v(n);
  for (size_t i = 0; i < n; ++i) {
    samples[i] = of[i] ? float(of[i]->samples) : 0.f;
    u[i] = float(ref.keys[i] >> 16);
    v[i] = float(ref.keys[i] & 0xffffu);
  }
  ply.properties.push_back({"samples", std::move(samples)});
  for (const oximetry::KineticsFigure& f : oximetry::kineticsFigures()) {
    std::vector<float> values(n, nan);
    for (size_t i = 0; i < n; ++i)
      if (of[i] && (of[i]->*f.value)) values[i] = float(*(of[i]->*f.value));
    ply.properties.push_back({f.key, std::move(values)});
  }
  ply.properties.push_back({"u_px", std::move(u), io::PlyType::kUInt16});
  ply.properties.push_back({"v_px", std::move(v), io::PlyType::kUInt16});
  ply.comments.push_back("mvhsi per-vertex occlusion kinetics, mm, centre camera frame; NaN: no figure");
  return ply;
}

// The desaturation depth (baseline − nadir) of `ref`'s vertices as fractions of kDepthScale (NaN without).
// A fixed scale, so runs compare by colour; a deeper fall shows at its top colour.
const oximetry::ColourScale kDepthScale{"Desaturation (StO\u2082 %)", 0, 40};

std::vector<float> depthFractions(const CaptureSurface& ref, const oximetry::VertexKinetics& k) {
  std::vector<float> out(ref.keys.size(), std::numeric_limits<float>::quiet_NaN());
  const auto of = kineticsOf(ref, k);
  for (size_t i = 0; i < out.size(); ++i)
    if (of[i] && of[i]->baseline_pct && of[i]->nadir_pct)
      out[i] = float((*of[i]->baseline_pct - *of[i]->nadir_pct) / (kDepthScale.hi - kDepthScale.lo));
  return out;
}

// Adds one figure: its PNG file and, in the page, the same bytes as a data: URI with its caption.
void addFigure(SurfaceReport& out, const std::string& file, const std::string& caption, const cv::Mat& img) {
  std::vector<uchar> png;
  cv::imencode(".png", img, png);
  std::string bytes(png.begin(), png.end());
  out.html += fmt::format(
      "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\"><figcaption>{0} ({2})"
      "</figcaption></figure>\n",
      htmlEscape(caption), base64(bytes), file);
  out.pngs.emplace_back(file, std::move(bytes));
}

std::string cell(const json& v) { return v.is_number() ? fmt::format("{:.2f}", v.get<double>()) : "–"; }

std::string summaryTable(const json& vertices) {
  std::string h =
      "<table><tr><th>figure (per vertex)</th><th>vertices</th><th>median</th><th>IQR</th></tr>\n";
  for (const oximetry::KineticsFigure& f : oximetry::kineticsFigures()) {
    const json s = vertices.value(f.key, json());
    h += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n", f.key,
                     s.is_object() ? s["vertices"].dump() : "0", s.is_object() ? cell(s["median"]) : "–",
                     s.is_object() ? cell(s["p25"]) + " – " + cell(s["p75"]) : "–");
  }
  return h + "</table>\n";
}

}  // namespace

SurfacePlan surfacePlan(const std::vector<SurfaceCapture>& captures,
                        const std::optional<oximetry::OcclusionPhases>& phases) {
  SurfacePlan plan{captures, {}};
  std::sort(plan.captures.begin(), plan.captures.end(),
            [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  if (!phases) return plan;
  const SurfaceCapture *baseline = nullptr, *occlusion_end = nullptr, *peak = nullptr;
  for (const SurfaceCapture& c : plan.captures) {
    if (c.t_s < phases->occlusion_start_s) baseline = &c;
    if (c.t_s >= phases->occlusion_start_s && c.t_s < phases->release_s) occlusion_end = &c;
    if (c.t_s >= phases->release_s && c.tissue_sto2_pct &&
        (!peak || *c.tissue_sto2_pct > *peak->tissue_sto2_pct))
      peak = &c;
  }
  if (baseline) plan.snapshots.push_back({"snapshot_baseline.png", "Baseline", *baseline});
  if (occlusion_end)
    plan.snapshots.push_back({"snapshot_end_of_occlusion.png", "End of occlusion", *occlusion_end});
  if (peak) plan.snapshots.push_back({"snapshot_peak_hyperaemia.png", "Peak hyperaemia", *peak});
  return plan;
}

StatusOr<CaptureSurface> captureSurface(io::PlyData ply, bool keep_mesh) {
  const io::PlyProperty* u = ply.property("u_px");
  const io::PlyProperty* v = ply.property("v_px");
  const io::PlyProperty* sto2 = ply.property("sto2");
  if (!u || !v || !sto2)
    return absl::InvalidArgumentError(
        "surface PLY lacks u_px, v_px or sto2 (not a fused surface with its centre-view pixels)");
  CaptureSurface s;
  s.keys.reserve(u->values.size());
  for (size_t i = 0; i < u->values.size(); ++i)
    s.keys.push_back(
        oximetry::vertexKey(uint32_t(std::lround(u->values[i])), uint32_t(std::lround(v->values[i]))));
  s.sto2 = sto2->values;
  if (keep_mesh) {
    s.vertices_mm = std::move(ply.positions);
    s.faces = std::move(ply.faces);
  }
  return s;
}

SurfaceReport surfaceReport(const SurfacePlan& plan, const SurfaceMap& surfaces,
                            const std::optional<oximetry::OcclusionPhases>& phases) {
  SurfaceReport out;
  if (plan.captures.empty()) {
    out.html =
        "<p>No capture of this run was reconstructed in 3-D: no per-vertex kinetics or snapshots.</p>\n";
    return out;
  }
  std::vector<oximetry::SurfaceSample> samples;
  for (const SurfaceCapture& c : plan.captures) {
    const auto it = surfaces.find(c.capture_id);
    if (it == surfaces.end()) continue;
    oximetry::SurfaceSample s{c.t_s, it->second.keys, {}};
    s.sto2_pct.reserve(it->second.sto2.size());
    for (float x : it->second.sto2) s.sto2_pct.push_back(100 * x);
    samples.push_back(std::move(s));
  }
  out.html = fmt::format(
      "<p>{} of the run's {} captures with a 3-D surface read; a vertex is the same across "
      "captures by its centre-view pixel (u_px, v_px).</p>\n",
      samples.size(), plan.captures.size());
  if (samples.empty()) return out;
  const CaptureSurface* ref = nullptr;
  std::string ref_id;
  for (const Snapshot& s : plan.snapshots) {
    const auto it = surfaces.find(s.capture.capture_id);
    if (it != surfaces.end() && !it->second.vertices_mm.empty() && !ref)
      ref = &it->second, ref_id = it->first;
  }
  std::optional<oximetry::VertexKinetics> k;
  if (phases) {
    const int min = minSamples(samples.size());
    k = oximetry::vertexKinetics(samples, *phases, min);
    out.vertices = oximetry::summarise(*k);
    out.vertices["captures"] = samples.size();
    out.vertices["min_samples"] = min;
    out.vertices["reference_capture"] = ref ? json(ref_id) : json(nullptr);
    out.html +=
        fmt::format("<p>Kinetics of {} vertices (those with a value in at least {} of {} surfaces):</p>\n",
                    k->keys.size(), min, samples.size()) +
        summaryTable(out.vertices);
    if (ref) out.vertex_kinetics = kineticsPly(*ref, *k);
  } else {
    out.vertices = {{"captures", samples.size()}, {"count", 0}};
  }
  if (!ref) return out;
  const oximetry::SnapshotView view = oximetry::fitSnapshotView(ref->vertices_mm);
  for (const Snapshot& s : plan.snapshots) {
    const auto it = surfaces.find(s.capture.capture_id);
    if (it == surfaces.end() || it->second.vertices_mm.empty()) continue;
    const std::string caption =
        fmt::format("{} — capture {}, {:.1f} s protocol time", s.title, s.capture.capture_id, s.capture.t_s);
    const CaptureSurface& c = it->second;
    addFigure(out, s.file, caption, oximetry::surfaceSnapshot(c.vertices_mm, c.faces, c.sto2, view, caption));
  }
  if (k) {
    const std::string caption =
        fmt::format("Desaturation per vertex (baseline − nadir) over {} surfaces, on capture {}'s surface",
                    samples.size(), ref_id);
    // The picture's own title is shorter than the page's caption: it must fit beside the colour bar.
    const std::string title =
        fmt::format("Desaturation per vertex (baseline − nadir), {} surfaces", samples.size());
    addFigure(out, "snapshot_desaturation.png", caption,
              oximetry::surfaceSnapshot(ref->vertices_mm, ref->faces, depthFractions(*ref, *k), view, title,
                                        kDepthScale));
  }
  return out;
}

}  // namespace mvhsi::ctl
