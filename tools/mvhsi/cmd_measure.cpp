// SPDX-License-Identifier: Apache-2.0
// `mvhsi measure corners|plane|cylinder|wound|axial`: metrology on reconstructions (JSON on stdout).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/calib/board.h"
#include "core/io/image.h"
#include "core/io/json.h"
#include "core/io/ply.h"
#include "core/metrology/axial.h"
#include "core/metrology/corners.h"
#include "core/metrology/fit.h"
#include "core/metrology/wound.h"
#include "core/recon/capture.h"
#include "core/recon/mesh.h"
#include "core/views/rig.h"

namespace mvhsi::tools {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const Status& s) {
  std::cerr << "mvhsi measure: " << messageOf(s) << "\n";
  throw CLI::RuntimeError(1);
}

template <typename T>
T orFail(StatusOr<T> v) {
  if (!v.ok()) fail(v.status());
  return std::move(*v);
}

nlohmann::json pt(const cv::Point3d& p) { return {p.x, p.y, p.z}; }
nlohmann::json vec(const cv::Vec3d& v) { return {v[0], v[1], v[2]}; }

nlohmann::json planeJson(const metrology::PlaneFit& f) {
  return {{"normal", vec(f.normal)}, {"offset_mm", f.offset_mm},   {"centroid_mm", pt(f.centroid)},
          {"rms_mm", f.rms_mm},      {"max_abs_mm", f.max_abs_mm}, {"points", f.points},
          {"rejected", f.rejected}};
}

nlohmann::json cylinderJson(const metrology::CylinderFit& f) {
  return {{"axis_point_mm", pt(f.axis_point)},
          {"axis", vec(f.axis)},
          {"radius_mm", f.radius_mm},
          {"diameter_mm", f.diameter_mm()},
          {"diameter_sigma_mm", 2 * f.radius_sigma_mm},
          {"rms_mm", f.rms_mm},
          {"max_abs_mm", f.max_abs_mm},
          {"points", f.points},
          {"rejected", f.rejected}};
}

// Points of a PLY (cloud or mesh vertices), optionally only those whose `property` ≥ `min`; `filled`, when
// given, receives how many of them were hole-filled rather than matched (−1 where the PLY does not say: no
// `surface_quality` or `filled` property).
std::vector<cv::Point3d> plyPoints(const std::string& path, const std::string& filter,
                                   int* filled = nullptr) {
  io::PlyData d = orFail(io::readPly(path));
  std::string prop;
  double min = 0;
  if (!filter.empty()) {
    const size_t c = filter.find(':');
    if (c == std::string::npos)
      fail(absl::InvalidArgumentError("--min expects PROPERTY:VALUE, e.g. confidence:0.5"));
    prop = filter.substr(0, c);
    const std::string value = filter.substr(c + 1);
    char* end = nullptr;
    min = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(min))
      fail(absl::InvalidArgumentError(fmt::format("--min {}: '{}' is not a number", filter, value)));
    if (!d.property(prop))
      fail(absl::InvalidArgumentError(fmt::format("{}: has no property '{}'", path, prop)));
  }
  // Surface quality 1 is "filled" (recon::SurfaceQuality); older clouds carry only the `filled` flag.
  const auto* quality = d.property("surface_quality");
  const auto* filled_flag = d.property("filled");
  if (filled) *filled = quality || filled_flag ? 0 : -1;
  std::vector<cv::Point3d> p;
  for (size_t i = 0; i < d.positions.size(); ++i) {
    if (!prop.empty() && !(d.property(prop)->values[i] >= min)) continue;
    const auto& q = d.positions[i];
    p.emplace_back(q[0], q[1], q[2]);
    if (filled && *filled >= 0) *filled += quality ? quality->values[i] == 1 : filled_flag->values[i] > 0;
  }
  return p;
}

cv::Mat loadShot(const std::string& input) {
  if (fs::is_directory(input)) return orFail(recon::readCapture(input)).image;
  return orFail(io::readImage(input));
}

struct Args {
  std::string input, rig, board = "8x8", fit = "plane", ply, min, mesh, rim, lid = "quadratic";
  double square_mm = 4, outlier_sigma = 0, threshold_mm = 0.1, step_mm = 0;
  bool automatic = false;
  std::vector<std::string> inputs;
  std::vector<double> positions;
};

void runCorners(const Args& a) {
  const views::Rig rig = orFail(views::readRig(a.rig));
  const calib::BoardSpec board = orFail(calib::parseBoardSpec(a.board, a.square_mm));
  const cv::Mat image = loadShot(a.input);
  const auto m = orFail(metrology::triangulateBoardCorners(image, rig, board));
  std::vector<cv::Point3d> pts;
  nlohmann::json corners = nlohmann::json::array();
  for (const auto& c : m.corners) {
    pts.push_back(c.point);
    corners.push_back(
        {{"id", c.id}, {"xyz_mm", pt(c.point)}, {"views", c.views}, {"rms_px", c.reprojection_rms_px}});
  }
  nlohmann::json views_j = nlohmann::json::object();
  for (views::View v : views::kAllViews)
    views_j[std::string(views::viewName(v))] = {
        {"corners", m.corners_per_view[static_cast<size_t>(views::viewIndex(v))]},
        {"method", m.method[static_cast<size_t>(views::viewIndex(v))]}};
  nlohmann::json j = {{"corners", corners},
                      {"views", views_j},
                      {"reprojection_rms_px", m.reprojection_rms_px},
                      {"rig", {{"id", rig.identity.id}, {"sha256", rig.identity.content_sha256}}}};
  metrology::FitOptions fo;
  fo.outlier_sigma = a.outlier_sigma;
  if (a.fit == "plane")
    j["plane"] = planeJson(orFail(metrology::fitPlane(pts, fo)));
  else if (a.fit == "cylinder")
    j["cylinder"] = cylinderJson(orFail(metrology::fitCylinder(pts, fo)));
  else if (a.fit != "none")
    fail(absl::InvalidArgumentError(fmt::format("--fit '{}': plane, cylinder or none", a.fit)));
  std::cout << j.dump(2) << "\n";
}

void runFit(const Args& a, bool cylinder) {
  metrology::FitOptions fo;
  fo.outlier_sigma = a.outlier_sigma;
  int filled = -1;
  const auto pts = plyPoints(a.ply, a.min, &filled);
  nlohmann::json j = cylinder ? cylinderJson(orFail(metrology::fitCylinder(pts, fo)))
                              : planeJson(orFail(metrology::fitPlane(pts, fo)));
  // How much of what was measured is interpolated (hole-filled) rather than matched: of the points given to
  // the fit, before its outlier rejection.
  j["filled_points"] = filled >= 0 ? nlohmann::json(filled) : nlohmann::json();
  j["filled_share"] =
      filled >= 0 && !pts.empty() ? nlohmann::json(double(filled) / double(pts.size())) : nlohmann::json();
  std::cout << j.dump(2) << "\n";
}

// A directory: its mesh.ply, else the fused surface of `mvhsi fuse` (which by default writes no separate
// mesh) in it or in its parent (processed/ or processed/reconstruction/).
fs::path meshPath(const std::string& path) {
  if (!fs::is_directory(path)) return path;
  fs::path dir = fs::path(path).lexically_normal();
  if (!dir.has_filename()) dir = dir.parent_path();  // "processed/reconstruction/"
  for (const fs::path& p :
       {dir / "mesh.ply", dir / "surface_oximetry.ply", dir.parent_path() / "surface_oximetry.ply"})
    if (fs::exists(p)) return p;
  return dir / "mesh.ply";
}

recon::TriangleMesh loadMesh(const std::string& path) {
  return orFail(recon::meshFromPly(orFail(io::readPly(meshPath(path)))));
}

void runWound(const Args& a) {
  const recon::TriangleMesh mesh = loadMesh(a.mesh);
  std::vector<cv::Point3d> rim;
  std::string rim_source;
  if (!a.rim.empty()) {
    const nlohmann::json r = orFail(io::readJson(a.rim));
    try {
      const nlohmann::json& pts = r.is_array() ? r : r.contains("points_mm") ? r["points_mm"] : r["pixels"];
      const bool pixels = r.is_object() && r.contains("pixels");
      std::vector<cv::Point2d> px;
      for (const auto& q : pts) {
        if (pixels)
          px.emplace_back(q.at(0).get<double>(), q.at(1).get<double>());
        else
          rim.emplace_back(q.at(0).get<double>(), q.at(1).get<double>(), q.at(2).get<double>());
      }
      if (pixels) rim = orFail(metrology::rimFromPixels(mesh, px));
      rim_source = pixels ? "pixels" : "points";
    } catch (const nlohmann::json::exception& e) {
      fail(absl::InvalidArgumentError(fmt::format(
          "{}: rim must be [[x,y,z],…] (mm), {{\"points_mm\": …}} or {{\"pixels\": [[u,v],…]}} ({})", a.rim,
          e.what())));
    }
  } else if (a.automatic) {
    metrology::AutoRimOptions ro;
    ro.threshold_mm = a.threshold_mm;
    rim = orFail(metrology::detectWoundRim(mesh, ro));
    rim_source = "automatic";
  } else {
    fail(absl::InvalidArgumentError("give --rim RIM.json or --auto"));
  }
  metrology::WoundOptions wo;
  if (a.lid == "plane")
    wo.lid = metrology::LidModel::kPlane;
  else if (a.lid != "quadratic")
    fail(absl::InvalidArgumentError("--lid: quadratic or plane"));
  const auto w = orFail(metrology::measureWound(mesh, rim, wo));
  nlohmann::json rim_j = nlohmann::json::array();
  for (const auto& p : w.rim) rim_j.push_back(pt(p));
  nlohmann::json j = {{"projected_area_mm2", w.projected_area_mm2},
                      {"surface_area_mm2", w.surface_area_mm2},
                      {"lid_area_mm2", w.lid_area_mm2},
                      {"perimeter_mm", w.perimeter_mm},
                      {"max_depth_mm", w.max_depth_mm},
                      {"mean_depth_mm", w.mean_depth_mm},
                      {"volume_mm3", w.volume_mm3},
                      {"hole_area_mm2", w.hole_area_mm2},
                      {"hole_volume_mm3", w.hole_volume_mm3},
                      {"total_volume_mm3", w.total_volume_mm3},
                      {"coverage", w.coverage},
                      {"filled_area_mm2", w.filled_area_mm2},
                      {"filled_volume_mm3", w.filled_volume_mm3},
                      {"deepest_point_filled", w.deepest_point_filled},
                      {"lid", w.lid == metrology::LidModel::kQuadratic ? "quadratic" : "plane"},
                      {"lid_rms_mm", w.lid_rms_mm},
                      {"deepest_point_mm", pt(w.deepest_point)},
                      {"rim_source", rim_source},
                      {"rim_mm", rim_j}};
  std::cout << j.dump(2) << "\n";
}

void runAxial(const Args& a) {
  std::vector<metrology::PlaneFit> planes;
  metrology::FitOptions fo;
  fo.outlier_sigma = a.outlier_sigma > 0 ? a.outlier_sigma : 4.0;
  for (const auto& p : a.inputs) planes.push_back(orFail(metrology::fitPlane(plyPoints(p, a.min), fo)));
  std::vector<double> pos = a.positions;
  if (pos.empty()) {
    if (!(a.step_mm > 0)) fail(absl::InvalidArgumentError("give --step MM or --positions a,b,…"));
    for (size_t i = 0; i < planes.size(); ++i) pos.push_back(a.step_mm * static_cast<double>(i));
  }
  const auto s = orFail(metrology::analyseAxialSeries(planes, pos));
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& st : s.steps)
    steps.push_back({{"nominal_mm", st.nominal_mm},
                     {"measured_mm", st.measured_mm},
                     {"error_mm", st.error_mm},
                     {"separation_sigma", st.separation_sigma},
                     {"resolved", st.resolved}});
  nlohmann::json pl = nlohmann::json::array();
  for (const auto& p : planes) pl.push_back(planeJson(p));
  std::cout << nlohmann::json{{"steps", steps},
                              {"rms_error_mm", s.rms_error_mm},
                              {"max_abs_error_mm", s.max_abs_error_mm},
                              {"all_resolved", s.all_resolved},
                              {"monotonic", s.monotonic},
                              {"planes", pl}}
                   .dump(2)
            << "\n";
}

}  // namespace

void register_measure(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("measure", "Metrology: board corners, plane/cylinder fits, wound, axial series");
  cmd->require_subcommand(1);
  auto a = std::make_shared<Args>();

  auto* corners =
      cmd->add_subcommand("corners", "Triangulate a chessboard's corners from all views of one shot and fit");
  corners->add_option("input", a->input, "Capture directory or multiview image")->required();
  corners->add_option("--rig", a->rig, "Rig calibration")->required()->check(CLI::ExistingFile);
  corners->add_option("--board", a->board, "Inner corners COLSxROWS (default 8x8)");
  corners->add_option("--square", a->square_mm, "Square size, mm (default 4)");
  corners->add_option("--fit", a->fit, "plane (default), cylinder or none");
  corners->add_option("--outlier-sigma", a->outlier_sigma,
                      "Drop fit outliers beyond this many robust σ (0 = off)");
  corners->callback([a] { runCorners(*a); });

  for (const char* kind : {"plane", "cylinder"}) {
    auto* fit =
        cmd->add_subcommand(kind, fmt::format("Fit a {} to the points of a PLY (cloud or mesh)", kind));
    fit->add_option("ply", a->ply, "PLY file")->required()->check(CLI::ExistingFile);
    fit->add_option("--min", a->min, "Only points with PROPERTY ≥ VALUE, e.g. confidence:0.5");
    fit->add_option("--outlier-sigma", a->outlier_sigma, "Drop outliers beyond this many robust σ (0 = off)");
    const bool cyl = std::string(kind) == "cylinder";
    fit->callback([a, cyl] { runFit(*a, cyl); });
  }

  auto* wound = cmd->add_subcommand("wound", "Wound area, perimeter, depth and volume on a mesh");
  wound->add_option("mesh", a->mesh, "mesh.ply or a reconstruction output directory")->required();
  wound->add_option("--rim", a->rim, "Rim JSON: [[x,y,z],…] mm, {\"points_mm\":…} or {\"pixels\":[[u,v],…]}");
  wound->add_flag("--auto", a->automatic, "Find the rim automatically");
  wound->add_option("--threshold-mm", a->threshold_mm,
                    "Automatic rim: depth that counts as wound (default 0.1)");
  wound->add_option("--lid", a->lid, "quadratic (default) or plane");
  wound->callback([a] { runWound(*a); });

  auto* axial =
      cmd->add_subcommand("axial", "Axial resolution: planes of a stage series, distances vs steps");
  axial->add_option("plys", a->inputs, "One PLY per stage position, in order")->required();
  axial->add_option("--step", a->step_mm, "Stage step, mm");
  axial->add_option("--positions", a->positions, "Stage positions, mm (instead of --step)")->delimiter(',');
  axial->add_option("--min", a->min, "Only points with PROPERTY ≥ VALUE");
  axial->callback([a] { runAxial(*a); });
}

}  // namespace mvhsi::tools
