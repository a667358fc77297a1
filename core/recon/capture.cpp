// SPDX-License-Identifier: Apache-2.0
#include "core/recon/capture.h"

#include <algorithm>
#include <cmath>

#include "core/base/sha256.h"
#include "core/calib/calibration_file.h"
#include "core/capture/manifest.h"
#include "core/io/json.h"
#include "core/io/obj.h"
#include "core/io/tiff.h"
#include "mvhsi/version.h"

namespace mvhsi::recon {
namespace {

namespace fs = std::filesystem;

nlohmann::json optionsJson(const ReconstructionOptions& o) {
  nlohmann::json pairs = nlohmann::json::array();
  for (auto v : o.pairs) pairs.push_back(std::string(views::viewName(v)));
  return {{"matcher", o.matcher},
          {"window", o.window},
          {"min_score", o.min_score},
          {"uniqueness_ratio", o.uniqueness_ratio},
          {"min_texture", o.min_texture},
          {"z_range_mm", {o.z_min_mm, o.z_max_mm}},
          {"fusion_tolerance_px", o.fusion.tolerance_px},
          {"min_pairs", o.fusion.min_pairs},
          {"fusion",
           {{"slope_tolerance", o.fusion.slope_tolerance},
            {"max_slope_factor", o.fusion.max_slope_factor},
            {"min_visibility_cos", o.fusion.min_visibility_cos},
            {"visibility_margin", o.fusion.visibility_margin}}},
          {"refine", {{"passes", o.refine.passes}, {"antialias", o.refine.antialias}}},
          {"max_disparity_sigma_px", o.max_disparity_sigma_px},
          {"use_offset_bias", o.use_offset_bias},
          {"single_pair",
           {{"enabled", o.single_pair.enabled},
            {"support_radius_mm", o.single_pair.support_radius_mm},
            {"max_fit_rms_mm", o.single_pair.max_fit_rms_mm},
            {"max_passes", o.single_pair.max_passes},
            {"off_surface_tolerance_px", o.single_pair.off_surface_tolerance_px},
            {"tolerance_px", o.single_pair.tolerance_px},
            {"min_score", o.single_pair.min_score}}},
          {"remove_jump_matches", o.remove_jump_matches},
          {"silhouette_slope_deg", o.silhouette_slope_deg},
          {"mesh_step", o.mesh_step},
          {"pairs", pairs},
          {"speckle_max_area_mm2", o.speckle_max_area_mm2},
          {"fill", {{"max_radius_mm", o.fill.max_radius_mm}, {"max_rms_mm", o.fill.max_rms_mm}}}};
}

nlohmann::json sharesJson(const PointShares& s) {
  return {{"pixels", s.pixels},
          {"matched", s.matched},
          {"single_pair", s.single_pair},
          {"filled", s.filled},
          {"empty", std::max(0.0, 1.0 - s.matched - s.filled)}};
}

}  // namespace

StatusOr<CaptureInput> readCapture(const fs::path& dir) {
  MVHSI_ASSIGN_OR_RETURN(const capture::Manifest m, capture::readManifest(dir));
  CaptureInput in;
  in.capture_id = m.capture_id;
  if (m.state != capture::CaptureState::Complete)
    return absl::FailedPreconditionError(fmt::format("capture {} is '{}', not complete{}", in.capture_id,
                                                     toString(m.state),
                                                     m.error.empty() ? "" : " (" + m.error + ")"));
  in.rig_calibration_id = m.rig.calibration_id;
  in.image_path = dir / (m.dslr ? m.dslr->file : "dslr/multiview.tiff");
  std::error_code ec;
  if (!fs::exists(in.image_path, ec))
    return absl::NotFoundError(fmt::format("capture {}: the DSLR multiview image {} is missing",
                                           in.capture_id, in.image_path.string()));
  auto img = io::readTiff(in.image_path);
  if (!img.ok())
    return absl::DataLossError(fmt::format("capture {}: {}", in.capture_id, messageOf(img.status())));
  in.image = std::move(*img);
  return in;
}

StatusOr<nlohmann::json> writeReconstruction(const Reconstruction& r, const views::Rig& rig,
                                             const ReconstructionOptions& options, const fs::path& out,
                                             const Clock& clock, const CaptureOutputOptions& output,
                                             nlohmann::json provenance) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec)
    return absl::PermissionDeniedError(
        fmt::format("{}: cannot create the output directory: {}", out.string(), ec.message()));
  nlohmann::json files = nlohmann::json::array();
  auto record = [&](const fs::path& p, std::string role) -> Status {
    MVHSI_ASSIGN_OR_RETURN(std::string sha, sha256File(p));
    files.push_back(
        {{"path", p.filename().string()}, {"sha256", sha}, {"bytes", fs::file_size(p)}, {"role", role}});
    return OkStatus();
  };
  const PointCloud& c = r.cloud;
  // Lossy below the noise (docs/capture-format.md): depth keeps 14 mantissa bits, ≤ 3.9 µm at 128–256 mm
  // (2.3 µm RMS), 20× below the matched points' 0.046 mm RMS on the flat board and 4× below the filled
  // ones' 0.009 mm; confidence and spread 12 (relative 1.2e-4). The noise bits cost 30–60 % of these files.
  auto map = [](const char* description, int bits) {
    return io::TiffWriteOptions{.compression = io::TiffCompression::kDeflate,
                                .description = description,
                                .float_mantissa_bits = bits};
  };
  MVHSI_RETURN_IF_ERROR(io::writeTiff(out / "depth.tiff", c.depthMm(),
                                      map("mvhsi depth z in mm, centre view, NaN = none", 14)));
  MVHSI_RETURN_IF_ERROR(record(out / "depth.tiff", "depth"));
  if (output.write_diagnostics) {
    MVHSI_RETURN_IF_ERROR(
        io::writeTiff(out / "confidence.tiff", c.confidence, map("mvhsi confidence 0..1", 12)));
    MVHSI_RETURN_IF_ERROR(record(out / "confidence.tiff", "confidence"));
    MVHSI_RETURN_IF_ERROR(io::writeTiff(out / "spread.tiff", c.spread_mm, map("mvhsi pair spread mm", 12)));
    MVHSI_RETURN_IF_ERROR(record(out / "spread.tiff", "spread"));
  }
  MVHSI_RETURN_IF_ERROR(io::writeTiff(
      out / "surface_quality.tiff", c.surfaceQuality(),
      {io::TiffCompression::kDeflate,
       "mvhsi surface quality: 0 none, 1 filled, 2 one pair, 3/4/5 two/three/four pairs agreeing"}));
  MVHSI_RETURN_IF_ERROR(record(out / "surface_quality.tiff", "surface-quality"));
  if (output.write_cloud) {
    MVHSI_RETURN_IF_ERROR(io::writePly(out / "cloud.ply", cloudToPly(c), output.ply_format));
    MVHSI_RETURN_IF_ERROR(record(out / "cloud.ply", "cloud"));
  }
  if (output.write_mesh) {
    const io::PlyData mesh = meshToPly(r.mesh);
    MVHSI_RETURN_IF_ERROR(io::writePly(out / "mesh.ply", mesh, output.ply_format));
    MVHSI_RETURN_IF_ERROR(record(out / "mesh.ply", "mesh"));
    if (output.write_obj) {
      MVHSI_RETURN_IF_ERROR(io::writeObj(out / "mesh.obj", mesh));
      MVHSI_RETURN_IF_ERROR(record(out / "mesh.obj", "mesh-obj"));
    }
  }
  nlohmann::json pairs = nlohmann::json::array();
  for (const auto& p : r.pairs)
    pairs.push_back({{"pair", fmt::format("centre-{}", views::viewName(p.view))},
                     {"baseline_mm", p.baseline_mm},
                     {"rectified_size", {p.rectified_size.width, p.rectified_size.height}},
                     {"disparity_range_px", {p.min_disparity, p.min_disparity + p.num_disparities - 1}},
                     {"valid_fraction", p.valid_fraction},
                     {"centre_coverage", p.centre_coverage},
                     {"inlier_fraction", p.inlier_fraction},
                     {"refine_added", p.refine_added},
                     {"refine_replaced", p.refine_replaced},
                     {"imprecise_matches", p.imprecise},
                     {"timings_ms",
                      {{"rectify", p.rectify_ms},
                       {"match", p.match_ms},
                       {"refine", p.refine_ms},
                       {"triangulate", p.triangulate_ms}}}});
  const cv::Mat z = c.depthMm();
  double zmin = 0, zmax = 0;
  cv::minMaxLoc(z, &zmin, &zmax, nullptr, nullptr, c.pairs > 0);
  const int valid = c.validCount();
  const int centre_pixels = cv::countNonZero(rig.layout.viewMask(views::View::kCentre));
  double spread_sum = 0;
  int spread_n = 0;
  for (int v = 0; v < c.spread_mm.rows; ++v)
    for (int u = 0; u < c.spread_mm.cols; ++u)
      if (c.pairs.at<uint8_t>(v, u) >= 2) spread_sum += c.spread_mm.at<float>(v, u), ++spread_n;
  nlohmann::json j = {
      {"schema", "mvhsi.reconstruction/1"},
      {"software", {{"name", "mvhsi"}, {"version", kVersion}, {"git", gitRevision()}}},
      {"created_at", calib::isoUtc(clock.wallNow())},
      {"rig", {{"id", rig.identity.id}, {"sha256", rig.identity.content_sha256}}},
      {"options", optionsJson(options)},
      {"centre_view_roi", {c.roi.x, c.roi.y, c.roi.width, c.roi.height}},
      {"pairs", pairs},
      {"cloud",
       {{"valid_points", valid},
        {"coverage", centre_pixels ? double(valid) / centre_pixels : 0.0},
        {"matched_points", c.matchedCount()},
        {"single_pair_points", cv::countNonZero(c.pairs == 1)},
        {"filled_points", c.filledCount()},
        {"shares",
         {{"centre_view", sharesJson(r.centre_view)}, {"target_region", sharesJson(r.target_region)}}},
        {"single_pair",
         {{"candidates", r.single_pair.candidates},
          {"judged_by_surface", r.single_pair.by_surface},
          {"kept_by_surface", r.single_pair.kept_surface},
          {"kept_by_visibility", r.single_pair.kept_visible},
          {"removed", r.single_pair.removed}}},
        {"off_surface_points_removed", r.off_surface_points},
        {"jump_points_removed", r.jump_points},
        {"silhouette_points_removed", r.silhouette_points},
        {"speckle_points_removed", r.speckle_points},
        {"z_range_mm", {zmin, zmax}},
        {"mean_spread_mm", spread_n ? spread_sum / spread_n : 0.0}}},
      {"mesh",
       {{"vertices", r.mesh.vertices.size()},
        {"faces", r.mesh.faces.size()},
        {"surface_area_mm2", r.mesh.surfaceAreaMm2()}}},
      {"timings_ms", {{"total", r.total_ms}, {"fuse", r.fuse_ms}, {"fill", r.fill_ms}, {"mesh", r.mesh_ms}}},
      {"files", files}};
  for (auto& [k, v] : provenance.items()) j[k] = v;
  MVHSI_RETURN_IF_ERROR(io::writeJson(out / "results.json", j));
  return j;
}

StatusOr<nlohmann::json> reconstructCapture(const fs::path& capture_dir, const views::Rig& rig,
                                            const ReconstructionOptions& options, const fs::path& out_dir,
                                            const Clock& clock, const CaptureOutputOptions& output) {
  MVHSI_ASSIGN_OR_RETURN(CaptureInput in, readCapture(capture_dir));
  nlohmann::json warnings = nlohmann::json::array();
  if (!in.rig_calibration_id.empty() && !rig.identity.id.empty() && in.rig_calibration_id != rig.identity.id)
    warnings.push_back(fmt::format("capture was taken with calibration {} but is reconstructed with {}",
                                   in.rig_calibration_id, rig.identity.id));
  if (in.image.size() != rig.camera.image_size)
    return absl::InvalidArgumentError(
        fmt::format("capture {}: {} is {}×{} but the rig {} was calibrated for {}×{}", in.capture_id,
                    in.image_path.string(), in.image.cols, in.image.rows, rig.identity.id,
                    rig.camera.image_size.width, rig.camera.image_size.height));
  MVHSI_ASSIGN_OR_RETURN(auto rec, Reconstructor::create(rig, options));
  auto r = rec->reconstruct(in.image);
  if (!r.ok()) return annotate(r.status(), fmt::format("capture {}", in.capture_id));
  nlohmann::json provenance = {{"capture_id", in.capture_id},
                               {"capture_dir", capture_dir.string()},
                               {"input", in.image_path.lexically_relative(capture_dir).string()},
                               {"warnings", warnings}};
  return writeReconstruction(*r, rig, rec->options(), out_dir, clock, output, provenance);
}

}  // namespace mvhsi::recon
