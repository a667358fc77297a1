// SPDX-License-Identifier: Apache-2.0
// Acceptance of the 3-D core on the simulated rig (issue 4), on renders of sim/ made in-process and cached
// on disk for the test binary (tests/core/support/sim_support.h). Clean renders as the issue defines them:
// no defocus, no lens blur, no diffraction, no specular highlights; shot/read noise (~1.5 DN), vignetting
// and board grain on. Tolerances: the bars where it gives them, else derived next to the check.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/calib/mono_calibration.h"
#include "core/metrology/corners.h"
#include "core/metrology/fit.h"
#include "core/views/rig_calibration.h"
#include "tests/core/support/sim_support.h"

namespace mvhsi {
namespace {

using mvhsi::testing::cleanParams;
using mvhsi::testing::renderSimScene;

std::vector<calib::CalibrationImage> imagesOf(const mvhsi::testing::SimScene& s) {
  std::vector<calib::CalibrationImage> out;
  for (const auto& shot : s.shots) out.push_back({shot.label, shot.image});
  return out;
}

cv::Vec3d vec3(const nlohmann::json& a) { return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()}; }

// Mono calibration (15 shots of the 15 mm board, tube removed) and the joint real–virtual calibration
// (15 shots of the 5 mm board): the rig all other acceptance tests measure with.
struct Calibrated {
  calib::MonoCalibration mono;
  views::RigCalibration rig;
  nlohmann::json truth;
};

StatusOr<Calibrated> calibrateSimRig() {
  MVHSI_ASSIGN_OR_RETURN(const auto* mono_shots, renderSimScene("calib_mono", cleanParams(), false));
  MVHSI_ASSIGN_OR_RETURN(const auto* rig_shots, renderSimScene("calib_stereo", cleanParams(), false));
  Calibrated c;
  c.truth = rig_shots->rig_truth;
  MVHSI_ASSIGN_OR_RETURN(c.mono, calib::calibrateMono(imagesOf(*mono_shots), calib::BoardSpec{9, 6, 15.0}));
  views::RigCalibrationOptions o;
  o.camera = c.mono.camera;
  o.lens_views = c.mono.corner_sets;
  o.refine_intrinsics = true;
  MVHSI_ASSIGN_OR_RETURN(c.rig, views::calibrateRig(imagesOf(*rig_shots), calib::BoardSpec{7, 5, 5.0}, o));
  return c;
}

TEST(SimAcceptance, CalibrationRecoversTheSimulatedRig) {
  auto c = calibrateSimRig();
  ASSERT_TRUE(c.ok()) << c.status();
  const auto& t = c->truth;
  // Mono: focal length within 0.05 % (issue 4).
  const double fx_true = t["dslr"]["fx"].get<double>();
  std::printf("mono: rms %.3f px, fx %.3f (truth %.3f, %+.4f %%), cx %+.3f px, cy %+.3f px\n", c->mono.rms_px,
              c->mono.camera.fx(), fx_true, 100 * (c->mono.camera.fx() / fx_true - 1),
              c->mono.camera.cx() - t["dslr"]["cx"].get<double>(), c->mono.camera.cy() - t["dslr"]["cy"].get<double>());
  EXPECT_EQ(c->mono.usedCount(), 15);
  EXPECT_NEAR(c->mono.camera.fx(), fx_true, 5e-4 * fx_true);
  EXPECT_NEAR(c->mono.camera.fy(), t["dslr"]["fy"].get<double>(), 5e-4 * fx_true);
  // Rig: each real–virtual baseline within 0.02 mm, each mirror normal within 0.3 mrad (issue 4).
  const views::Rig& rig = c->rig.rig;
  EXPECT_NEAR(rig.camera.fx(), fx_true, 5e-4 * fx_true);
  for (views::View v : views::kMirrorViews) {
    const int m = views::mirrorIndex(v);
    const auto& tm = t["mirrors"][static_cast<size_t>(m)];
    const double base_true = 2 * tm["distance_mm"].get<double>();
    const double tilt = calib::angleMrad(rig.mirrors[static_cast<size_t>(m)].normal, vec3(tm["normal"]));
    const auto& pr = rig.pairs[static_cast<size_t>(m)];
    std::printf("pair centre-%-6s baseline %.4f mm (truth %.4f, %+.4f, 1σ %.4f)  normal error %.3f mrad (1σ %.3f)  "
                "rms %.3f px  epipolar %.3f px  shots %d (partial %d)%s\n",
                std::string(views::viewName(v)).c_str(), rig.baselineMm(v), base_true, rig.baselineMm(v) - base_true,
                c->rig.sigma[static_cast<size_t>(m)].baseline_mm, tilt, c->rig.sigma[static_cast<size_t>(m)].normal_mrad,
                pr.rms_px, pr.epipolar_rms_px, pr.shots_used, pr.partial_shots,
                pr.free_stereo_ok ? fmt::format("  free stereo: baseline {:.4f}", pr.free_baseline_mm).c_str() : "");
    EXPECT_NEAR(rig.baselineMm(v), base_true, 0.02) << views::viewName(v);
    EXPECT_LT(tilt, 0.3) << views::viewName(v);
    EXPECT_GE(pr.shots_used, 3) << views::viewName(v);
    // Corners are located to ~0.05 px: the epipolar error of a consistent pair is of that order.
    EXPECT_LT(pr.epipolar_rms_px, 0.2) << views::viewName(v);
  }
  // The tube's far end: the layout depends on it (4.5 px per mm at the centre view's edge).
  std::printf("tube far end %.3f mm (truth %.3f), %s\n", rig.tube.far_mm, t["tube"]["far_plane"]["d"].get<double>(),
              rig.tube.far_source.c_str());
  EXPECT_NEAR(rig.tube.far_mm, t["tube"]["far_plane"]["d"].get<double>(), 1.0);
}

}  // namespace
}  // namespace mvhsi

namespace mvhsi {
namespace {

struct CornerErrors {
  double mean_mm = 0, max_mm = 0, mean_dz_mm = 0;
  int n = 0;
};

// Each triangulated corner against the nearest true corner (4 mm apart, errors are hundredths: unambiguous).
CornerErrors cornerErrors(const metrology::CornerMetrology& m, const nlohmann::json& truth) {
  CornerErrors e;
  for (const auto& c : m.corners) {
    double best = 1e18, dz = 0;
    for (const auto& q : truth["corners_3d"]) {
      const cv::Point3d t(q[0].get<double>(), q[1].get<double>(), q[2].get<double>());
      const double d = cv::norm(c.point - t);
      if (d < best) best = d, dz = c.point.z - t.z;
    }
    e.mean_mm += best, e.mean_dz_mm += dz, e.max_mm = std::max(e.max_mm, best), ++e.n;
  }
  if (e.n) e.mean_mm /= e.n, e.mean_dz_mm /= e.n;
  return e;
}

TEST(SimAcceptance, DISABLED_CornerMetrologyProbe) {
  auto flat = renderSimScene("checkerboard_flat", cleanParams(), true);
  auto cyl = renderSimScene("checkerboard_cylinder", cleanParams(), true);
  ASSERT_TRUE(flat.ok() && cyl.ok());
  auto rig = mvhsi::testing::rigFromSimTruth((*flat)->rig_truth, 160, 190);
  ASSERT_TRUE(rig.ok());
  const calib::BoardSpec board{8, 8, 4.0};
  auto mf = metrology::triangulateBoardCorners((*flat)->shots[0].image, *rig, board);
  auto mc = metrology::triangulateBoardCorners((*cyl)->shots[0].image, *rig, board);
  ASSERT_TRUE(mf.ok() && mc.ok());
  std::vector<cv::Point3d> pf, pc;
  for (const auto& c : mf->corners) pf.push_back(c.point);
  for (const auto& c : mc->corners) pc.push_back(c.point);
  auto plane = metrology::fitPlane(pf);
  auto cylf = metrology::fitCylinder(pc);
  const auto ef = cornerErrors(*mf, (*flat)->shots[0].truth), ec = cornerErrors(*mc, (*cyl)->shots[0].truth);
  std::printf("truth rig: flat plane rms %.4f, mean err %.4f dz %.4f; cyl D %.4f ± %.4f rms %.4f mean err %.4f dz %.4f\n",
              plane->rms_mm, ef.mean_mm, ef.mean_dz_mm, cylf->diameter_mm(), 2 * cylf->radius_sigma_mm, cylf->rms_mm,
              ec.mean_mm, ec.mean_dz_mm);
  for (int v = 0; v < 5; ++v) std::printf("  view %d: flat %d cyl %d\n", v, mf->corners_per_view[v], mc->corners_per_view[v]);
  std::vector<cv::Point3d> tc;
  for (const auto& q : (*cyl)->shots[0].truth["corners_3d"]) tc.emplace_back(q[0].get<double>(), q[1].get<double>(), q[2].get<double>());
  auto ft = metrology::fitCylinder(tc);
  std::printf("truth corners: D %.5f\n", ft->diameter_mm());
  // Error pattern of the triangulated corners: radial error vs angle around the true axis.
  const auto& T = (*cyl)->shots[0].truth;
  const cv::Vec3d ax(T["axis_dir"][0].get<double>(), T["axis_dir"][1].get<double>(), T["axis_dir"][2].get<double>());
  const cv::Vec3d ap(T["axis_point"][0].get<double>(), T["axis_point"][1].get<double>(), T["axis_point"][2].get<double>());
  for (const auto& c : mc->corners) {
    const cv::Vec3d w = cv::Vec3d(c.point.x, c.point.y, c.point.z) - ap;
    const cv::Vec3d r = w - w.dot(ax) * ax;
    if (c.id % 8 == 3) std::printf("  id %2d views %d radial err %+.4f  x %.2f\n", c.id, c.views, cv::norm(r) - 28.85, c.point.x);
  }
}

}  // namespace
}  // namespace mvhsi
