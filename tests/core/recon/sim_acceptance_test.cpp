// SPDX-License-Identifier: Apache-2.0
// Acceptance of the 3-D core on the simulated rig (issue 4), on renders of sim/ made in-process and cached
// on disk (tests/core/support/sim_support.h), measured with the rig calibrated from the sim's calibration
// shots (tests/core/support/sim_calibration.h). Clean renders as the issue defines them:
// no defocus, no lens blur, no diffraction, no specular highlights; shot/read noise (~1.5 DN), vignetting
// and board grain on. Tolerances: the bars where it gives them, else derived next to the check.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/metrology/axial.h"
#include "core/metrology/corners.h"
#include "core/metrology/fit.h"
#include "core/metrology/wound.h"
#include "core/recon/reconstructor.h"
#include "core/views/rig_calibration.h"
#include "tests/core/support/sim_calibration.h"
#include "tests/core/support/sim_support.h"
#include "tests/core/support/truth_errors.h"

namespace mvhsi {
namespace {

using mvhsi::testing::calibratedSimRig;
using mvhsi::testing::calibrateSimRig;
using mvhsi::testing::cleanParams;
using mvhsi::testing::cornerErrors;
using mvhsi::testing::point3;
using mvhsi::testing::pointsOf;
using mvhsi::testing::rememberCalibratedSimRig;
using mvhsi::testing::renderSimScene;
using mvhsi::testing::SurfaceErrors;
using mvhsi::testing::surfaceErrors;
using mvhsi::testing::trueSurfaceDistance;

cv::Vec3d vec3(const nlohmann::json& a) {
  return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()};
}

TEST(SimAcceptance, CalibrationRecoversTheSimulatedRig) {
  auto c = calibrateSimRig();
  ASSERT_TRUE(c.ok()) << c.status();
  rememberCalibratedSimRig(c->rig.rig);
  const auto& t = c->truth;
  // Mono: focal length within 0.05 % (issue 4).
  const double fx_true = t["dslr"]["fx"].get<double>();
  std::printf("mono: rms %.3f px, fx %.3f (truth %.3f, %+.4f %%), cx %+.3f px, cy %+.3f px\n", c->mono.rms_px,
              c->mono.camera.fx(), fx_true, 100 * (c->mono.camera.fx() / fx_true - 1),
              c->mono.camera.cx() - t["dslr"]["cx"].get<double>(),
              c->mono.camera.cy() - t["dslr"]["cy"].get<double>());
  EXPECT_EQ(c->mono.usedCount(), 15);
  EXPECT_NEAR(c->mono.camera.fx(), fx_true, 5e-4 * fx_true);
  EXPECT_NEAR(c->mono.camera.fy(), t["dslr"]["fy"].get<double>(), 5e-4 * fx_true);
  // Rig: each real–virtual baseline within 0.02 mm, each mirror normal within 0.3 mrad (issue 4).
  const views::Rig& rig = c->rig.rig;
  std::printf("rig: rms %.3f px, fx %.3f (%+.4f %%), fy %.3f (%+.4f %%), cx %+.3f px, cy %+.3f px\n",
              rig.rms_px, rig.camera.fx(), 100 * (rig.camera.fx() / fx_true - 1), rig.camera.fy(),
              100 * (rig.camera.fy() / t["dslr"]["fy"].get<double>() - 1),
              rig.camera.cx() - t["dslr"]["cx"].get<double>(),
              rig.camera.cy() - t["dslr"]["cy"].get<double>());
  EXPECT_NEAR(rig.camera.fx(), fx_true, 5e-4 * fx_true);
  for (views::View v : views::kMirrorViews) {
    const int m = views::mirrorIndex(v);
    const auto& tm = t["mirrors"][static_cast<size_t>(m)];
    const double base_true = 2 * tm["distance_mm"].get<double>();
    const double tilt = calib::angleMrad(rig.mirrors[static_cast<size_t>(m)].normal, vec3(tm["normal"]));
    const auto& pr = rig.pairs[static_cast<size_t>(m)];
    std::printf(
        "pair centre-%-6s baseline %.4f mm (truth %.4f, %+.4f, 1σ %.4f)  normal error %.3f mrad (1σ %.3f)  "
        "rms %.3f px  epipolar %.3f px  shots %d (partial %d)%s\n",
        std::string(views::viewName(v)).c_str(), rig.baselineMm(v), base_true, rig.baselineMm(v) - base_true,
        c->rig.sigma[static_cast<size_t>(m)].baseline_mm, tilt,
        c->rig.sigma[static_cast<size_t>(m)].normal_mrad, pr.rms_px, pr.epipolar_rms_px, pr.shots_used,
        pr.partial_shots,
        pr.free_stereo_ok ? fmt::format("  free stereo: baseline {:.4f}", pr.free_baseline_mm).c_str() : "");
    EXPECT_NEAR(rig.baselineMm(v), base_true, 0.02) << views::viewName(v);
    EXPECT_LT(tilt, 0.3) << views::viewName(v);
    EXPECT_GE(pr.shots_used, 3) << views::viewName(v);
    // Corners are located to ~0.05 px: the epipolar error of a consistent pair is of that order.
    EXPECT_LT(pr.epipolar_rms_px, 0.2) << views::viewName(v);
  }
  // The tube's far end: the layout depends on it (4.5 px per mm at the centre view's edge).
  std::printf("tube far end %.3f mm (truth %.3f), %s\n", rig.tube.far_mm,
              t["tube"]["far_plane"]["d"].get<double>(), rig.tube.far_source.c_str());
  EXPECT_NEAR(rig.tube.far_mm, t["tube"]["far_plane"]["d"].get<double>(), 1.0);
}

// ---------------------------------------------------------------------------------------------------------
// Measurements with the calibrated rig.

const calib::BoardSpec kMetrologyBoard{8, 8, 4.0};  // the scenes' 8×8 inner corners, 4 mm squares

// Corner localisation error budget (used by several bars below). The calibration's reprojection RMS is
// ≈ 0.05 px per corner (both axes, i.e. ≈ 0.035 px per axis). One pair's depth step per pixel of disparity
// is z²/(f·B) = 170²/(3273·70) = 0.126 mm; a disparity from two corners has σ ≈ √2·0.035 = 0.05 px → 0.0063
// mm per pair, and a corner seen in all five views (four pairs, sharing the centre observation) ≈ 0.0063·
// √((1+1/4)/2) ≈ 0.005 mm along z, the board's normal being within 10° of z. The calibration leaves
// mirror distances ±0.01 mm (1σ, i.e. baselines ±0.02 mm, 3e-4 relative) and the focal length
// ±0.01 %: a scale error of depth ≤ 3e-4·170 = 0.05 mm, common to all corners, which moves the whole
// board (the mean 3-D error) but hardly its shape (plane RMS, cylinder diameter).
constexpr double kCornerDepthSigmaMm = 0.005;

TEST(SimAcceptance, CornerMetrologyOfTheFlatAndCylinderBoards) {
  auto rig = calibratedSimRig();
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto flat = renderSimScene("checkerboard_flat", cleanParams(), false);
  auto cyl = renderSimScene("checkerboard_cylinder", cleanParams(), false);
  ASSERT_TRUE(flat.ok()) << flat.status();
  ASSERT_TRUE(cyl.ok()) << cyl.status();
  auto mf = metrology::triangulateBoardCorners((*flat)->shots[0].image, *rig, kMetrologyBoard);
  auto mc = metrology::triangulateBoardCorners((*cyl)->shots[0].image, *rig, kMetrologyBoard);
  ASSERT_TRUE(mf.ok()) << mf.status();
  ASSERT_TRUE(mc.ok()) << mc.status();
  // All 64 corners, each from several views (the board is in every view of this rig).
  EXPECT_EQ(mf->corners.size(), 64u);
  EXPECT_EQ(mc->corners.size(), 64u);
  auto plane = metrology::fitPlane(pointsOf(*mf));
  auto cylf = metrology::fitCylinder(pointsOf(*mc));
  ASSERT_TRUE(plane.ok()) << plane.status();
  ASSERT_TRUE(cylf.ok()) << cylf.status();
  const auto ef = cornerErrors(*mf, (*flat)->shots[0].truth), ec = cornerErrors(*mc, (*cyl)->shots[0].truth);
  const double d_true = (*cyl)->shots[0].truth["diameter_mm"].get<double>();
  std::printf(
      "corners flat: plane rms %.4f mm (max %.4f), 3-D error mean %.4f max %.4f mm, mean dz %+.4f mm, "
      "reprojection %.3f px, views %d/%d/%d/%d/%d\n",
      plane->rms_mm, plane->max_abs_mm, ef.mean_mm, ef.max_mm, ef.mean_dz_mm, mf->reprojection_rms_px,
      mf->corners_per_view[0], mf->corners_per_view[1], mf->corners_per_view[2], mf->corners_per_view[3],
      mf->corners_per_view[4]);
  std::printf(
      "corners cylinder: diameter %.4f mm (truth %.2f, %+.4f, 2σ %.4f), fit rms %.4f mm, 3-D error mean "
      "%.4f max %.4f mm, mean dz %+.4f mm, views %d/%d/%d/%d/%d\n",
      cylf->diameter_mm(), d_true, cylf->diameter_mm() - d_true, 4 * cylf->radius_sigma_mm, cylf->rms_mm,
      ec.mean_mm, ec.max_mm, ec.mean_dz_mm, mc->corners_per_view[0], mc->corners_per_view[1],
      mc->corners_per_view[2], mc->corners_per_view[3], mc->corners_per_view[4]);
  // Plane RMS: the bar ≈ 0.003 mm. The corners' out-of-plane scatter is ≈ kCornerDepthSigmaMm
  // (0.005 mm for a corner seen in all five views, less where the mirror views are sharper) reduced by the
  // 3 fitted parameters of 64 points (×√(61/64)): 0.003–0.005 mm; 0.005 mm is the bar, 1.7× the issue's
  // typical figure and still 2.4× better than the paper's 0.012 mm.
  EXPECT_LT(plane->rms_mm, 0.005);
  // Cylinder Ø. The 64 corners cover only 72° of arc, where radius and axis position trade off: the fit's
  // own 1σ (its covariance with the measured residual RMS) is ≈ 0.017 mm on the diameter, and a 3e-4
  // depth-scale error of the calibration adds ≤ 0.02 mm. Here: within 3σ of the fit's own uncertainty.
  // The 0.02 mm bar is CylinderCornerDiameterWithinTwoHundredths below.
  EXPECT_NEAR(cylf->diameter_mm(), d_true, 3 * 2 * cylf->radius_sigma_mm);
  EXPECT_LT(cylf->rms_mm, 0.01);
  // Mean 3-D corner error ≈ 0.035 mm (issue 4): dominated by the calibration's common depth-scale error
  // (≤ 0.05 mm at 3σ, see above) plus the 0.005 mm noise; 0.05 mm is the bar.
  EXPECT_LT(ef.mean_mm, 0.05);
  EXPECT_LT(ec.mean_mm, 0.05);
}

// The bar for the corner-fitted cylinder: Ø within 0.02 mm of 57.70. The 64 corners cover 72° of
// arc, where radius and axis position trade off: corners located to ≈ 0.04 px per corner (saddle-point
// refinement, calib/board.h) give the fit a 1σ of ≈ 0.012 mm on the diameter, so the bar is ≈ 1.6σ.
// bench/recon/corner_bias_report shows each view's corner errors against the true projections.
TEST(SimAcceptance, CylinderCornerDiameterWithinTwoHundredths) {
  auto rig = calibratedSimRig();
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto cyl = renderSimScene("checkerboard_cylinder", cleanParams(), false);
  ASSERT_TRUE(cyl.ok()) << cyl.status();
  auto mc = metrology::triangulateBoardCorners((*cyl)->shots[0].image, *rig, kMetrologyBoard);
  ASSERT_TRUE(mc.ok()) << mc.status();
  auto cylf = metrology::fitCylinder(pointsOf(*mc));
  ASSERT_TRUE(cylf.ok()) << cylf.status();
  const double d_true = (*cyl)->shots[0].truth["diameter_mm"].get<double>();
  std::printf("corners cylinder: diameter %.4f mm (truth %.2f, %+.4f)\n", cylf->diameter_mm(), d_true,
              cylf->diameter_mm() - d_true);
  EXPECT_NEAR(cylf->diameter_mm(), d_true, 0.02);
}

void printSurface(const char* what, const SurfaceErrors& e, const recon::Reconstruction& r) {
  std::printf(
      "dense %s: region %d px, coverage %.4f (matched %.4f), RMS over the best 95 %% %.4f mm, RMS over all "
      "%.4f mm, bias "
      "%+.4f mm, |err| p99 %.4f mm; %.0f ms\n",
      what, e.region, e.coverage, double(e.matched) / std::max(e.region, 1), e.rms_best95_mm, e.rms_all_mm,
      e.bias_mm, e.p99_abs_mm, r.total_ms);
  for (const auto& p : r.pairs)
    std::printf(
        "  pair centre-%-6s disparities %d, coverage %.3f, inliers %.3f, match %.0f ms, slanted refinement "
        "+%d / %d replaced, %.0f ms\n",
        std::string(views::viewName(p.view)).c_str(), p.num_disparities, p.centre_coverage, p.inlier_fraction,
        p.match_ms, p.refine_added, p.refine_replaced, p.refine_ms);
  std::printf("  speckles removed %d, filled %d of %d unmatched view pixels (radius %d px), %.0f ms\n",
              r.speckle_points, r.fill.filled, r.fill.candidates, r.fill.radius_px, r.fill_ms);
}

// Coverage and RMS of the board's centre-view region by surface slope (angle between the true normal and the
// line of sight, from the truth point of each pixel).
void printBySlope(const recon::PointCloud& cloud, const views::Rig& rig, const mvhsi::testing::SimShot& shot,
                  const SurfaceErrors& e) {
  const int object_id = shot.truth["object_id"].get<int>();
  const auto slope_of = mvhsi::testing::trueSurfaceSlopeDeg(shot.truth);
  const auto distance = trueSurfaceDistance(shot.truth);
  const cv::Mat mask = rig.layout.viewMask(views::View::kCentre);
  constexpr double kEdges[] = {0, 30, 40, 50, 60, 70, 90};
  int region[6] = {}, valid[6] = {};
  double sum2[6] = {};
  for (int v = 0; v < cloud.size().height; ++v)
    for (int u = 0; u < cloud.size().width; ++u) {
      const int x = u + cloud.roi.x, y = v + cloud.roi.y;
      if (!mask.at<uint8_t>(v, u) || shot.view_id.at<uint8_t>(y, x) != 0 ||
          shot.object_id.at<uint8_t>(y, x) != object_id)
        continue;
      const cv::Vec3f tp = shot.point.at<cv::Vec3f>(y, x);
      if (!std::isfinite(tp[0])) continue;
      const double slope = slope_of(cv::Vec3d(tp[0], tp[1], tp[2]));
      int b = 0;
      while (b < 5 && slope >= kEdges[b + 1]) ++b;
      ++region[b];
      if (!cloud.valid(u, v)) continue;
      const cv::Vec3f p = cloud.xyz.at<cv::Vec3f>(v, u);
      const double err = distance(cv::Vec3d(p[0], p[1], p[2]));
      ++valid[b], sum2[b] += err * err;
    }
  for (int b = 0; b < 6; ++b)
    if (region[b])
      std::printf("  slope %2.0f–%2.0f°: %6.3f of the region, coverage %.3f, RMS %.4f mm\n", kEdges[b],
                  kEdges[b + 1], double(region[b]) / std::max(e.region, 1),
                  double(valid[b]) / std::max(region[b], 1), std::sqrt(sum2[b] / std::max(valid[b], 1)));
}

// Dense NCC surfaces (issue 4): within 0.03 mm RMS of the truth over ≥ 95 % of the centre view (of the
// board's part of it). Why 0.03 mm is reachable: one pair's depth per pixel of disparity is
// z²/(f·B) ≈ 0.126 mm at 170 mm; four pairs fused with inverse-variance weights give 0.063 mm per pixel of
// (common) disparity noise, so the bar asks for ≈ 0.25 px disparity RMS per pair — a sub-pixel NCC
// matcher on a textured surface reaches 0.05–0.15 px. The board's black squares (41 % of it) carry no
// matchable texture (grain 0.37 DN against 0.7 DN noise: NCC ≈ 0.2 at the true disparity), so the surface
// there is the reconstruction's hole filling (recon/hole_fill.h) from the matched squares and edges around:
// the "matched" coverage is printed beside the total. "RMS over ≥ 95 %": the RMS of the 95 % of the
// region's pixels with the smallest errors, pixels without a point counting as infinitely wrong.
//
// On the cylinder, square fronto-parallel windows lose the flanks (with 70 mm baselines at 170 mm a 45° slope
// changes the disparity by 0.4 px per pixel); the slanted-window refinement (stereo/surface_refine.h:
// re-matching on the right image warped along the surface predicted by the previous pass, the warp
// low-passed where it minifies) recovers them up to ≈ 70°. Beyond it, only the mirror camera on the flank's
// side sees the surface well: the fusion keeps a pair whose own surface faces its camera when no two pairs
// agree, and its tolerance grows with the depth step per pixel; the centre-pixel interpolation tells a steep
// slope from a depth edge by its neighbours; hole filling shrinks its window where the flank's curvature
// defeats a 4 mm quadratic. Beyond ≈ 70° the centre view itself is the limit (its pixels' footprint on the
// board stretched more than 3×); bench/recon/recon_slope_report shows what each pair and each stage
// gives per slope bin.
class DenseBoard : public ::testing::TestWithParam<const char*> {};

TEST_P(DenseBoard, WithinThreeHundredthsOfAMillimetre) {
  auto rig = calibratedSimRig();
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto scene = renderSimScene(GetParam(), cleanParams(), true);
  ASSERT_TRUE(scene.ok()) << scene.status();
  const auto& shot = (*scene)->shots[0];
  auto rec = recon::Reconstructor::create(*rig, {});
  ASSERT_TRUE(rec.ok()) << rec.status();
  auto r = (*rec)->reconstruct(shot.image);
  ASSERT_TRUE(r.ok()) << r.status();
  const auto e = surfaceErrors(r->cloud, *rig, shot, shot.truth["object_id"].get<int>(),
                               trueSurfaceDistance(shot.truth));
  printSurface(GetParam(), e, *r);
  printBySlope(r->cloud, *rig, shot, e);
  EXPECT_GT(e.region, 100000);
  EXPECT_GE(e.coverage, 0.95);
  EXPECT_LE(e.rms_best95_mm, 0.03);
}

INSTANTIATE_TEST_SUITE_P(SimAcceptance, DenseBoard,
                         ::testing::Values("checkerboard_flat", "checkerboard_cylinder"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                           return std::string(info.param).substr(std::string("checkerboard_").size());
                         });

// Axial series (paper 2.4.1, Fig. 10): the flat board on a stage along the camera axis, reconstructed
// densely at each position (as the paper does); planes fitted to each cloud (4σ trimming, as `mvhsi measure
// axial`) must resolve every stage step. Budget of a step (difference of two plane offsets): the points'
// scatter (≈ 0.025 mm, correlated over the grain's ~10 px, so ≈ 5000 independent samples per board:
// 0.0004 mm per plane), sub-pixel bias that changes as the board moves (≤ 0.01 px of disparity: ≤ 0.0013 mm
// per pair), the calibration's depth-scale error (≤ 3e-4 × step). Bar: |step error| ≤ 0.005 mm; "resolved"
// (analyseAxialSeries) also requires the two point sets to be > 3σ of their scatter apart.
struct AxialCase {
  const char* name;
  const char* scene;
  double step_mm;
};

class AxialSeries : public ::testing::TestWithParam<AxialCase> {};

TEST_P(AxialSeries, ResolvesEveryStep) {
  const char* scene = GetParam().scene;
  const double step_mm = GetParam().step_mm;
  auto rig = calibratedSimRig();
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto series = renderSimScene(scene, cleanParams(), false);
  ASSERT_TRUE(series.ok()) << series.status();
  auto rec = recon::Reconstructor::create(*rig, {});
  ASSERT_TRUE(rec.ok()) << rec.status();
  std::vector<metrology::PlaneFit> planes;
  std::vector<double> positions;
  double ms = 0;
  for (const auto& shot : (*series)->shots) {
    auto r = (*rec)->reconstruct(shot.image);
    ASSERT_TRUE(r.ok()) << shot.label << ": " << r.status();
    ms += r->total_ms;
    std::vector<cv::Point3d> pts;
    for (int v = 0; v < r->cloud.size().height; ++v)
      for (int u = 0; u < r->cloud.size().width; ++u)
        if (r->cloud.valid(u, v)) {
          const cv::Vec3f p = r->cloud.xyz.at<cv::Vec3f>(v, u);
          pts.emplace_back(p[0], p[1], p[2]);
        }
    metrology::FitOptions fo;
    fo.outlier_sigma = 4;
    auto plane = metrology::fitPlane(pts, fo);
    ASSERT_TRUE(plane.ok()) << shot.label << ": " << plane.status();
    planes.push_back(*plane);
    positions.push_back(shot.truth["stage_offset_mm"].get<double>());
  }
  auto a = metrology::analyseAxialSeries(planes, positions);
  ASSERT_TRUE(a.ok()) << a.status();
  std::printf(
      "axial %s (%.2f mm steps, %zu positions, dense, %.0f ms per shot): step error rms %.4f mm, max %.4f "
      "mm, all resolved %d, monotonic %d\n",
      scene, step_mm, planes.size(), ms / static_cast<double>(planes.size()), a->rms_error_mm,
      a->max_abs_error_mm, a->all_resolved, a->monotonic);
  for (size_t i = 0; i < a->steps.size(); ++i) {
    const auto& s = a->steps[i];
    std::printf(
        "  step %2zu: nominal %.4f measured %.4f error %+.4f mm, separation %.0fσ, plane rms %.4f mm (%d "
        "points)\n",
        i, s.nominal_mm, s.measured_mm, s.error_mm, s.separation_sigma, planes[i + 1].rms_mm,
        planes[i + 1].points);
    EXPECT_TRUE(s.resolved) << "step " << i;
    EXPECT_LE(std::abs(s.error_mm), 0.005) << "step " << i;
  }
  EXPECT_TRUE(a->all_resolved);
  EXPECT_TRUE(a->monotonic);
}

INSTANTIATE_TEST_SUITE_P(SimAcceptance, AxialSeries,
                         ::testing::Values(AxialCase{"HalfMillimetreSteps", "axial_series", 0.5},
                                           AxialCase{"QuarterMillimetreSteps", "axial_series_fine", 0.25}),
                         [](const ::testing::TestParamInfo<AxialCase>& info) { return info.param.name; });

// Wound model (paper 2.4.2): dense reconstruction of the heel-like dome with its crater, measured with the
// true rim and with the automatic rim, against the scene's construction values.
TEST(SimAcceptance, WoundModelAreaDepthAndVolume) {
  auto rig = calibratedSimRig();
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto wound = renderSimScene("wound_model", cleanParams(), false);
  ASSERT_TRUE(wound.ok()) << wound.status();
  const auto& shot = (*wound)->shots[0];
  const auto& t = shot.truth;
  auto rec = recon::Reconstructor::create(*rig, {});
  ASSERT_TRUE(rec.ok()) << rec.status();
  auto r = (*rec)->reconstruct(shot.image);
  ASSERT_TRUE(r.ok()) << r.status();
  std::printf("wound: %d points, mesh %zu faces, %.0f ms\n", r->cloud.validCount(), r->mesh.faces.size(),
              r->total_ms);
  std::vector<cv::Point3d> rim;
  for (const auto& q : t["rim_3d"]) rim.push_back(mvhsi::testing::point3(q));
  const double area = t["area_projected_mm2"].get<double>(), depth = t["max_depth_mm"].get<double>(),
               volume = t["volume_mm3"].get<double>(), bed = t["wound_bed_area_mm2"].get<double>();
  auto given = metrology::measureWound(r->mesh, rim);
  ASSERT_TRUE(given.ok()) << given.status();
  auto auto_rim = metrology::detectWoundRim(r->mesh);
  ASSERT_TRUE(auto_rim.ok()) << auto_rim.status();
  auto automatic = metrology::measureWound(r->mesh, *auto_rim);
  ASSERT_TRUE(automatic.ok()) << automatic.status();
  for (auto [name, w] : {std::pair{"true rim", &*given}, {"automatic rim", &*automatic}})
    std::printf(
        "wound (%s): rim polygon %.2f mm² (truth %.2f, %+.2f %%), covered %.2f mm², bed area %.2f (truth "
        "%.2f, %+.2f %%), "
        "max depth %.4f mm (truth %.2f, %+.4f), volume %.2f mm³ (truth %.2f, %+.2f %%), coverage %.4f, lid "
        "rms %.4f mm; holes %.2f mm² → total volume %.2f mm³ (%+.2f %%)\n",
        name, w->rim_polygon_area_mm2, area, 100 * (w->rim_polygon_area_mm2 / area - 1),
        w->projected_area_mm2, w->surface_area_mm2, bed, 100 * (w->surface_area_mm2 / bed - 1),
        w->max_depth_mm, depth, w->max_depth_mm - depth, w->volume_mm3, volume,
        100 * (w->volume_mm3 / volume - 1), w->coverage, w->lid_rms_mm, w->hole_area_mm2, w->total_volume_mm3,
        100 * (w->total_volume_mm3 / volume - 1));
  // Tolerances. Area: the 72 true rim points span a polygon 0.13 % smaller than the ellipse (inscribed
  // polygon), projected on the rim plane instead of the dome's tangent plane (< 0.1 %): 0.5 %. The mesh
  // covers only part of it (printed `coverage`: the crater's steep wall is lost, as on the cylinder's
  // flanks), so the area is the rim polygon's.
  EXPECT_NEAR(given->rim_polygon_area_mm2, area, 0.005 * area);
  // Max depth: the deepest vertex of the flat crater bottom is the maximum of many vertices with ≈ 0.03 mm
  // noise (+2–3σ), the lid there is known to ±0.01 mm (lid RMS 0.015 mm), a depth-scale error of 3e-4 is
  // negligible: 0.1 mm.
  EXPECT_NEAR(given->max_depth_mm, depth, 0.1);
  // Volume over the whole rim (holes interpolated): the window (11 px = 0.57 mm) rounds the rim's crease
  // (≈ perimeter 48 mm × slope change 2 × 0.28² / 6 ≈ 1.3 mm³), the interpolation over the lost wall
  // (≈ 5 % of its ≈ 12 mm³), a lid offset of 0.01 mm over 170 mm² (1.7 mm³): ≈ 1.5 %; bar 3 %.
  EXPECT_NEAR(given->total_volume_mm3, volume, 0.03 * volume);
  // Automatic rim: the outline of the cells deeper than 0.1 mm (ρ = 0.9915 of the crater: −1.7 % of the
  // area), one raster cell (≈ 0.1 mm, ±3 % over the 48 mm perimeter) outside; the window's rounding of the
  // crease moves the 0.1 mm contour inwards by up to half a window (0.28 mm × 48 mm = 8 %): area within
  // 10 %, depth as above, volume within 3 % (the ring between the two rims holds < 0.5 mm³).
  EXPECT_NEAR(automatic->rim_polygon_area_mm2, area, 0.10 * area);
  EXPECT_NEAR(automatic->max_depth_mm, depth, 0.1);
  EXPECT_NEAR(automatic->total_volume_mm3, volume, 0.03 * volume);
}

}  // namespace
}  // namespace mvhsi
