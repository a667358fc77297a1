// SPDX-License-Identifier: Apache-2.0
// `mvhsi calibrate mono|stereo`: camera and real–virtual (mirror) stereo calibration from chessboard shots.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>
#include <memory>

#include "core/base/clock.h"
#include "core/calib/calibration_file.h"
#include "core/calib/mono_calibration.h"
#include "core/io/image.h"
#include "core/io/json.h"

namespace mvhsi::tools {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const Status& s) {
  std::cerr << "mvhsi calibrate: " << messageOf(s) << "\n";
  throw CLI::RuntimeError(1);
}

nlohmann::json viewsJson(const std::vector<calib::ViewReport>& views) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& v : views) {
    nlohmann::json j = {{"name", v.name}, {"used", v.used}};
    if (v.used) {
      j["rms_px"] = v.rms_px;
      j["corners"] = v.corners;
      j["detector"] = v.detector;
    } else {
      j["reason"] = v.reason;
    }
    a.push_back(std::move(j));
  }
  return a;
}

nlohmann::json cameraJson(const calib::CameraModel& c) {
  return {{"image_size", {c.image_size.width, c.image_size.height}},
          {"K", io::matToJson(cv::Mat(c.K))},
          {"distortion", io::matToJson(c.distMat())}};
}

struct CommonArgs {
  std::string board = "9x6";
  double square_mm = 0;
  std::string out;
};

void addCommon(CLI::App* cmd, CommonArgs& a) {
  cmd->add_option("--board", a.board, "Inner corners COLSxROWS, e.g. 9x6")->required();
  cmd->add_option("--square", a.square_mm, "Square size in mm")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--out", a.out, "Calibration file to write (OpenCV YAML)")->required();
}

std::vector<calib::CalibrationImage> loadImages(const std::vector<std::string>& paths) {
  std::vector<calib::CalibrationImage> images;
  for (const auto& p : paths) {
    auto img = io::readImage(p);
    if (!img.ok()) fail(img.status());
    images.push_back({fs::path(p).filename().string(), std::move(*img)});
  }
  return images;
}

fs::path cameraInfoPath(const fs::path& out, std::string_view camera) {
  return out.parent_path() / fmt::format("{}_{}_camera_info.yaml", out.stem().string(), camera);
}

void runMono(const CommonArgs& a, const std::vector<std::string>& paths, bool fix_k3, bool zero_tangent) {
  auto board = calib::parseBoardSpec(a.board, a.square_mm);
  if (!board.ok()) fail(board.status());
  calib::MonoCalibrationOptions options;
  options.fix_k3 = fix_k3;
  options.zero_tangential = zero_tangent;
  auto cal = calib::calibrateMono(loadImages(paths), *board, options);
  if (!cal.ok()) fail(cal.status());
  SteadyClock clock;
  auto identity = calib::newCalibrationIdentity(clock, "camera");
  if (Status s = calib::writeCameraCalibration(a.out, *cal, &identity); !s.ok()) fail(s);
  const fs::path info = cameraInfoPath(a.out, "camera");
  if (Status s = calib::writeRosCameraInfo(info, "camera", cal->camera); !s.ok()) fail(s);
  nlohmann::json used = nlohmann::json::array(), rejected = nlohmann::json::array();
  for (const auto& v : cal->views) (v.used ? used : rejected).push_back(v.name);
  nlohmann::json out = cameraJson(cal->camera);
  out["rms_px"] = cal->rms_px;
  out["views"] = viewsJson(cal->views);
  out["used"] = used;
  out["rejected"] = rejected;
  out["calibration"] = {{"file", a.out}, {"id", identity.id}, {"sha256", identity.content_sha256}};
  out["camera_info"] = info.string();
  std::cout << out.dump(2) << "\n";
}

}  // namespace

void register_calibrate(CLI::App& app) {
  auto* cmd = app.add_subcommand("calibrate", "Calibrate the DSLR (mono) or the mirror rig / a camera pair (stereo)");
  cmd->require_subcommand(1);

  auto mono_args = std::make_shared<CommonArgs>();
  auto mono_images = std::make_shared<std::vector<std::string>>();
  auto fix_k3 = std::make_shared<bool>(false);
  auto zero_tangent = std::make_shared<bool>(false);
  auto* mono = cmd->add_subcommand("mono", "Intrinsics + distortion (k1,k2,p1,p2,k3) from chessboard photos; "
                                           "prints a JSON summary");
  addCommon(mono, *mono_args);
  mono->add_flag("--fix-k3", *fix_k3, "Keep k3 = 0");
  mono->add_flag("--zero-tangent", *zero_tangent, "Keep p1 = p2 = 0");
  mono->add_option("images", *mono_images, "Chessboard images")->required()->check(CLI::ExistingFile);
  mono->callback([=] { runMono(*mono_args, *mono_images, *fix_k3, *zero_tangent); });
}

}  // namespace mvhsi::tools
