// SPDX-License-Identifier: Apache-2.0
#include "core/pipeline/surface_provider.h"

#include <opencv2/imgproc.hpp>

#include "core/base/atomic_file.h"
#include "core/recon/capture.h"
#include "core/recon/mesh.h"
#include "core/recon/point_cloud.h"
#include "core/spectral/capture_cube.h"
#include "core/spectral/reflectance.h"
#include "core/views/multiview.h"
#include "core/views/rig.h"

namespace mvhsi::pipeline {

namespace fs = std::filesystem;

Status ReconstructorCache::Entry::prepare(const recon::ReconstructionOptions& options) {
  if (reconstructor) return OkStatus();
  MVHSI_ASSIGN_OR_RETURN(reconstructor, recon::Reconstructor::create(rig, options));
  return OkStatus();
}

StatusOr<ReconstructorCache::Entry*> ReconstructorCache::get(const fs::path& rig_path) {
  MVHSI_ASSIGN_OR_RETURN(std::string text, readFile(rig_path));
  if (entry_ && text == rig_text_) return &*entry_;
  entry_.reset();
  Entry e;
  MVHSI_ASSIGN_OR_RETURN(e.rig, views::readRig(rig_path));
  entry_ = std::move(e);
  rig_text_ = std::move(text);
  return &*entry_;
}

SurfaceProvider reconstructionProvider(const recon::ReconstructionOptions& options, const Clock& clock,
                                       const KeepOutputs& keep, ReconstructorCache* cache) {
  const recon::CaptureOutputOptions output{
      .write_cloud = keep.cloud, .write_mesh = keep.mesh, .write_diagnostics = keep.diagnostics};
  return [options, &clock, output, cache](const fs::path& capture_dir, const fs::path& rig_path,
                                          const fs::path& out_dir,
                                          const ProgressFn& progress) -> StatusOr<Surface> {
    ReconstructorCache own;
    MVHSI_ASSIGN_OR_RETURN(ReconstructorCache::Entry * prepared, (cache ? cache : &own)->get(rig_path));
    const views::Rig& rig = prepared->rig;
    MVHSI_ASSIGN_OR_RETURN(recon::CaptureInput in, recon::readCapture(capture_dir));
    if (in.image.size() != rig.camera.image_size) {
      return absl::InvalidArgumentError(
          fmt::format("capture {}: {} is {}×{} but the rig {} was calibrated for {}×{}", in.capture_id,
                      in.image_path.string(), in.image.cols, in.image.rows, rig.identity.id,
                      rig.camera.image_size.width, rig.camera.image_size.height));
    }
    progress("reconstruction", 0.05, "rectifying the four real-virtual pairs");
    MVHSI_RETURN_IF_ERROR(prepared->prepare(options));
    recon::Reconstructor* rec = prepared->reconstructor.get();
    progress("reconstruction", 0.15, "matching and triangulating");
    auto r = rec->reconstruct(in.image);
    if (!r.ok()) return annotate(r.status(), fmt::format("capture {}", in.capture_id));
    progress("reconstruction", 0.9, "writing the depth, confidence and spread maps");
    nlohmann::json warnings = nlohmann::json::array();
    if (!in.rig_calibration_id.empty() && !rig.identity.id.empty() &&
        in.rig_calibration_id != rig.identity.id) {
      warnings.push_back(fmt::format("capture was taken with calibration {} but is reconstructed with {}",
                                     in.rig_calibration_id, rig.identity.id));
    }
    const nlohmann::json provenance = {{"capture_id", in.capture_id},
                                       {"capture_dir", capture_dir.string()},
                                       {"input", in.image_path.lexically_relative(capture_dir).string()},
                                       {"warnings", warnings}};
    const fs::path recon_dir = out_dir / "reconstruction";
    MVHSI_ASSIGN_OR_RETURN(
        nlohmann::json report,
        recon::writeReconstruction(*r, rig, rec->options(), recon_dir, clock, output, provenance));
    Surface s;
    s.ply = r->mesh.faces.empty() ? recon::cloudToPly(r->cloud) : recon::meshToPly(r->mesh);
    s.centre_camera = rig.viewCamera(views::View::kCentre);
    MVHSI_ASSIGN_OR_RETURN(views::MultiviewImage views, views::splitMultiview(in.image, rig.layout));
    cv::Mat centre = views.view[static_cast<size_t>(views::viewIndex(views::View::kCentre))];
    if (centre.depth() == CV_16U) centre.convertTo(centre, CV_8U, 1.0 / 257.0);
    if (centre.channels() == 1) cv::cvtColor(centre, centre, cv::COLOR_GRAY2BGR);
    s.centre_view = centre.clone();
    // A CCD → centre-view matrix in the rig file itself (most rig files have none). The rig's registration
    // sidecar is read by the registration stage (stages.cpp), so a bad one cannot cost the reconstruction.
    if (auto stored = registration::loadRegistration(rig_path); stored.ok()) s.ccd_to_centre = *stored;
    s.report = report;
    if (report.contains("files")) {
      for (const auto& f : report["files"]) s.files.push_back(recon_dir / f["path"].get<std::string>());
    }
    s.files.push_back(recon_dir / "results.json");
    return s;
  };
}

fs::path registrationSidecar(const fs::path& rig_path) {
  fs::path p = rig_path;
  p.replace_extension(".registration.json");
  return p;
}

StatusOr<registration::Registration> registerCapture(const fs::path& capture_dir, const fs::path& rig_path,
                                                     const registration::RegistrationOptions& options,
                                                     double band_nm) {
  MVHSI_ASSIGN_OR_RETURN(views::Rig rig, views::readRig(rig_path));
  MVHSI_ASSIGN_OR_RETURN(recon::CaptureInput in, recon::readCapture(capture_dir));
  MVHSI_ASSIGN_OR_RETURN(views::MultiviewImage views, views::splitMultiview(in.image, rig.layout));
  MVHSI_ASSIGN_OR_RETURN(spectral::CaptureSpectral cap, spectral::readCaptureSpectral(capture_dir));
  MVHSI_ASSIGN_OR_RETURN(spectral::CalibrationFrames frames, cap.calibrationFrames());
  MVHSI_ASSIGN_OR_RETURN(spectral::ReflectanceResult refl, spectral::computeReflectance(cap.sample, frames));
  const int band = band_nm > 0.0 ? refl.reflectance.findBand(band_nm, 1e9) : -1;
  const cv::Mat ccd = band >= 0 ? refl.reflectance.plane(band) : refl.reflectance.bandMean();
  auto reg = registration::registerImages(
      ccd, views.view[static_cast<size_t>(views::viewIndex(views::View::kCentre))], options);
  if (!reg.ok()) return annotate(reg.status(), fmt::format("capture {}", in.capture_id));
  reg->source = fmt::format("sift on capture {}", in.capture_id);
  return reg;
}

}  // namespace mvhsi::pipeline
