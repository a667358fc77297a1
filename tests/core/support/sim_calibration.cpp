// SPDX-License-Identifier: Apache-2.0
#include "tests/core/support/sim_calibration.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <optional>

#include "core/base/sha256.h"
#include "tests/core/support/sim_support.h"

namespace mvhsi::testing {
namespace {

namespace fs = std::filesystem;

std::vector<calib::CalibrationImage> imagesOf(const SimScene& s) {
  std::vector<calib::CalibrationImage> out;
  for (const auto& shot : s.shots) out.push_back({shot.label, shot.image});
  return out;
}

fs::path rigCachePath() {
  const char* b = std::getenv("MVHSI_BUILD_DIR");
  const std::string id =
      sha256Hex(fmt::format("calibrated-rig|{}",
                            sourceTreeHash({"sim", "core/spectral", "core/calib", "core/views"})))
          .substr(0, 24);
  return fs::path(b ? b : fs::temp_directory_path().string()) / "test-cache" / "rig" / (id + ".yml");
}

struct RigCache {
  std::mutex mutex;
  std::optional<views::Rig> rig;
};
RigCache& rigCache() {
  static RigCache cache;
  return cache;
}

}  // namespace

StatusOr<SimCalibration> calibrateSimRig() {
  MVHSI_ASSIGN_OR_RETURN(const auto* mono_shots, renderSimScene("calib_mono", cleanParams(), false));
  MVHSI_ASSIGN_OR_RETURN(const auto* rig_shots, renderSimScene("calib_stereo", cleanParams(), false));
  SimCalibration c;
  c.truth = rig_shots->rig_truth;
  MVHSI_ASSIGN_OR_RETURN(c.mono, calib::calibrateMono(imagesOf(*mono_shots), calib::BoardSpec{9, 6, 15.0}));
  views::RigCalibrationOptions o;
  o.camera = c.mono.camera;
  o.lens_views = c.mono.corner_sets;
  o.refine_intrinsics = true;
  MVHSI_ASSIGN_OR_RETURN(c.rig, views::calibrateRig(imagesOf(*rig_shots), calib::BoardSpec{7, 5, 5.0}, o));
  return c;
}

void rememberCalibratedSimRig(const views::Rig& rig) {
  const fs::path path = rigCachePath();
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  const fs::path tmp = path.string() + fmt::format(".tmp-{}", ::getpid());
  views::Rig copy = rig;
  if (views::writeRig(tmp, &copy).ok()) fs::rename(tmp, path, ec);
  auto read_back = views::readRig(path);
  std::lock_guard<std::mutex> lock(rigCache().mutex);
  rigCache().rig = read_back.ok() ? *std::move(read_back) : copy;
}

StatusOr<views::Rig> calibratedSimRig() {
  {
    std::lock_guard<std::mutex> lock(rigCache().mutex);
    if (rigCache().rig) return *rigCache().rig;
  }
  if (auto r = views::readRig(rigCachePath()); r.ok()) {
    std::lock_guard<std::mutex> lock(rigCache().mutex);
    rigCache().rig = *r;
    return *r;
  }
  MVHSI_ASSIGN_OR_RETURN(SimCalibration c, calibrateSimRig());
  rememberCalibratedSimRig(c.rig.rig);
  std::lock_guard<std::mutex> lock(rigCache().mutex);
  return *rigCache().rig;
}

}  // namespace mvhsi::testing
