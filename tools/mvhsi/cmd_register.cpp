// SPDX-License-Identifier: Apache-2.0
// `mvhsi register --ccd CUBE|IMAGE --dslr CENTRE_VIEW [--band NM|mean] [--model homography] --out REG.json`
// `mvhsi register --capture DIR --rig rig.yml [--out REG.json]`: the CCD reflectance of a capture onto its
// DSLR centre view (cut with the rig's layout); without --out the result is the rig's sidecar
// (<rig>.registration.json), which `mvhsi fuse --rig` then uses for every capture.
#include <CLI/CLI.hpp>
#include <cctype>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/oximetry/oximetry_run.h"
#include "core/pipeline/surface_provider.h"
#include "core/registration/registration.h"

namespace mvhsi::tools {
namespace {

struct RegisterArgs {
  std::string ccd, dslr, capture, rig, out, band = "mean", model = "homography";
  double ratio = 0.75, ransac_px = 3.0, max_rms_px = 2.0, feature_scale = 0.0;
  int min_inliers = 12;
};

bool isImageFile(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".bmp";
}

// The CCD image: a band of a cube (nearest to --band nm) or the band mean, or a plain image file.
StatusOr<cv::Mat> ccdImage(const RegisterArgs& a) {
  if (isImageFile(a.ccd)) {
    cv::Mat m = cv::imread(a.ccd, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
    if (m.empty()) return absl::NotFoundError(fmt::format("{}: cannot read image", a.ccd));
    return m;
  }
  MVHSI_ASSIGN_OR_RETURN(spectral::SpectralCube cube, oximetry::readCubeFile(a.ccd, nullptr));
  if (a.band == "mean") return cube.bandMean();
  double nm = 0.0;
  try {
    nm = std::stod(a.band);
  } catch (const std::exception&) {
    return absl::InvalidArgumentError(
        fmt::format("--band: expected a wavelength in nm or 'mean', got '{}'", a.band));
  }
  const int b = cube.findBand(nm, 1e9);
  return cube.plane(b);
}

void run(const RegisterArgs& a) {
  auto fail = [](const Status& s) {
    std::cerr << "mvhsi register: " << messageOf(s) << "\n";
    throw CLI::RuntimeError(1);
  };
  const bool from_capture = !a.capture.empty();
  if (from_capture == (!a.ccd.empty() || !a.dslr.empty()) || (from_capture && a.rig.empty()) ||
      (!from_capture && (a.ccd.empty() || a.dslr.empty()))) {
    fail(absl::InvalidArgumentError("give either --ccd and --dslr, or --capture and --rig"));
  }
  std::string out = a.out;
  if (out.empty()) {
    if (!from_capture) fail(absl::InvalidArgumentError("--out is required with --ccd/--dslr"));
    out = pipeline::registrationSidecar(a.rig).string();
  }
  registration::RegistrationOptions o;
  auto model = registration::parseModel(a.model);
  if (!model.ok()) fail(model.status());
  o.model = *model;
  o.ratio = a.ratio;
  o.ransac_threshold_px = a.ransac_px;
  o.max_rms_px = a.max_rms_px;
  o.min_inliers = a.min_inliers;
  o.feature_scale = a.feature_scale;
  StatusOr<registration::Registration> reg = absl::UnknownError("");
  if (from_capture) {
    double nm = 0.0;
    if (a.band != "mean") {
      try {
        nm = std::stod(a.band);
      } catch (const std::exception&) {
        fail(absl::InvalidArgumentError(fmt::format("--band: expected nm or 'mean', got '{}'", a.band)));
      }
    }
    reg = pipeline::registerCapture(a.capture, a.rig, o, nm);
  } else {
    auto ccd = ccdImage(a);
    if (!ccd.ok()) fail(ccd.status());
    cv::Mat dslr = cv::imread(a.dslr, cv::IMREAD_COLOR);
    if (dslr.empty()) fail(absl::NotFoundError(fmt::format("{}: cannot read the DSLR centre view", a.dslr)));
    reg = registration::registerImages(*ccd, dslr, o);
  }
  if (!reg.ok()) fail(reg.status());
  if (Status s = registration::saveRegistration(out, *reg); !s.ok()) fail(s);
  std::cout << nlohmann::json{{"model", std::string(registration::modelName(reg->model))},
                              {"keypoints_ccd", reg->keypoints_moving},
                              {"keypoints_dslr", reg->keypoints_fixed},
                              {"matches", reg->matches},
                              {"inliers", reg->inliers},
                              {"rms_px", reg->rms_px},
                              {"median_px", reg->median_px},
                              {"max_px", reg->max_px},
                              {"output", out}}
                   .dump(2)
            << "\n";
}

}  // namespace

void register_register(CLI::App& app) {
  auto args = std::make_shared<RegisterArgs>();
  auto* cmd =
      app.add_subcommand("register", "Co-register the CCD image onto the DSLR centre view (SIFT + RANSAC)");
  cmd->add_option("--ccd", args->ccd, "CCD cube (ENVI/TIFF) or image");
  cmd->add_option("--dslr", args->dslr, "DSLR centre-view image");
  cmd->add_option("--capture", args->capture,
                  "Capture directory (spectral frames + DSLR shot of a textured target)");
  cmd->add_option("--rig", args->rig, "Rig calibration (view layout) for --capture");
  cmd->add_option("--out", args->out, "Registration JSON to write (default with --rig: the rig's sidecar)");
  cmd->add_option("--band", args->band, "Cube band to use, in nm, or 'mean'")->capture_default_str();
  cmd->add_option("--model", args->model, "homography, affine or similarity")->capture_default_str();
  cmd->add_option("--ratio", args->ratio, "Lowe ratio-test threshold")->capture_default_str();
  cmd->add_option("--ransac-px", args->ransac_px, "RANSAC inlier threshold (px)")->capture_default_str();
  cmd->add_option("--min-inliers", args->min_inliers, "Fail below this many inliers")->capture_default_str();
  cmd->add_option("--max-rms-px", args->max_rms_px, "Fail above this inlier RMS (px)")->capture_default_str();
  cmd->add_option("--feature-scale", args->feature_scale,
                  "Resample both images by this factor for SIFT, in (0, 1]; 0 = automatic (0.5 from 1 Mpx)")
      ->capture_default_str();
  cmd->callback([args] { run(*args); });
}

}  // namespace mvhsi::tools
