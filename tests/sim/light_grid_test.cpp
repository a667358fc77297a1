// SPDX-License-Identifier: Apache-2.0
// The light grid's interpolated ring-light irradiance against exact evaluation, and the shadow-ray shortcut
// of supporting planes.
#include "sim/light_grid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "sim/dslr_renderer.h"
#include "sim/rig.h"
#include "sim/scene.h"
#include "sim/scene_library.h"
#include "sim/tracer.h"
#include "test_util.h"

namespace mvhsi::sim {
namespace {

// The DSLR's full-resolution pixel rays, shading and lighting-node grid for a scene, as the renderer builds
// them (the light-grid tests compare its interpolation with exact evaluation).
struct FullResolutionGrid {
  FullResolutionGrid(const Rig& rig, const Scene& scene)
      : cam(rig.config().dslr.camera),
        rays(cam),
        tracer(rig, scene),
        sc(rig, scene, 0.0, ShadingContext::kDslr) {
    grid.build(
        cam.width, cam.height, [&](double u, double v) { return trace(u, v); }, sc);
  }
  Sample trace(double u, double v) const {
    const Vec3 d = rays.ray(u, v);
    return tracer.trace(Vec3::Zero(), d, d.z());
  }
  const CameraModel& cam;
  const PixelRayMap rays;
  const Tracer tracer;
  const ShadingContext sc;
  LightGrid grid;
};

TEST(LightGrid, InterpolatedIrradianceMatchesExactEvaluation) {
  const Rig rig(testing::rigConfig());
  auto scene = std::make_shared<Scene>();
  const int mi = scene->addMaterial(testing::flatMaterial(0.8));
  const Mat3 r = Eigen::AngleAxisd(0.2, Vec3(1, 0.3, 0).normalized()).toRotationMatrix();
  scene->addObject("board", std::make_unique<RectShape>(r, Vec3(-20, -15, 168), 0, 45, 0, 40), mi);
  scene->addObject("cloth",
                   std::make_unique<RectShape>(Mat3::Identity(), Vec3(0, 0, 210), -500, 500, -500, 500),
                   scene->addMaterial(testing::flatMaterial(0.03)), false);
  const FullResolutionGrid g(rig, *scene);  // full resolution: the renderer's node spacing
  const CameraModel& cam = g.cam;
  const ShadingContext& sc = g.sc;
  const LightGrid& grid = g.grid;
  auto trace = [&](double u, double v) { return g.trace(u, v); };
  double worst = 0, sum = 0;
  int n = 0;
  for (int y = 3; y < cam.height; y += 19)
    for (int x = 2; x < cam.width; x += 17) {
      const Sample s = trace(x, y);
      if (!s.valid() || s.object != 0) continue;
      const double e = sc.light(s).diffuse, ei = grid.irradiance(s, x, y, sc).diffuse;
      if (e <= 0) continue;
      worst = std::max(worst, std::abs(ei - e) / e);
      sum += std::abs(ei - e) / e;
      ++n;
    }
  EXPECT_GT(n, 3000);
  // Irradiance varies on mm scales (1/r², tube-rim penumbras ~5 mm wide, C¹ because the annulus is); bilinear
  // over 8 px (0.42 mm at the target) errs by ~(h/w)²/8 ≈ 1e-3 of one path's share at worst, far below the
  // shot noise of a well-exposed pixel (~0.7 %).
  EXPECT_LT(worst, 1e-3);
  EXPECT_LT(sum / n, 1e-4);
}

// A thin cylinder (R 6 mm: the normal turns ~4° per 8-px cell, beyond the 2° of plain interpolation) in
// front of a board it shadows: pixels there use the per-path weights of the nodes with their own normal.
TEST(LightGrid, PerPathInterpolationOnAFastCurvingSurfaceMatchesExactEvaluation) {
  const Rig rig(testing::rigConfig());
  auto scene = std::make_shared<Scene>();
  const int mi = scene->addMaterial(testing::flatMaterial(0.8));
  scene->addObject("rod",
                   std::make_unique<CylinderShape>(Vec3(3, 0, 168), Vec3(0.2, 1, 0).normalized(),
                                                   Vec3(0, 0, -1), 6.0, -30, 30),
                   mi);
  scene->addObject("board", std::make_unique<RectShape>(Mat3::Identity(), Vec3(0, 0, 180), -40, 40, -40, 40),
                   mi);
  const FullResolutionGrid g(rig, *scene);  // full resolution: the renderer's node spacing
  const CameraModel& cam = g.cam;
  const ShadingContext& sc = g.sc;
  const LightGrid& grid = g.grid;
  auto trace = [&](double u, double v) { return g.trace(u, v); };
  // Errors in units of the white level's irradiance: what a pixel's value sees.
  const double ref = sc.referenceIrradiance();
  double worst[2] = {0, 0}, sum[2] = {0, 0};
  int n[2] = {0, 0};
  for (int y = 3; y < cam.height; y += 7)
    for (int x = 2; x < cam.width; x += 5) {
      const Sample s = trace(x, y);
      if (!s.valid()) continue;
      const double err = std::abs(grid.irradiance(s, x, y, sc).diffuse - sc.light(s).diffuse) / ref;
      // The light this pixel would get with no object shadows: one ring sample of every path is ¼ of it.
      const double unshadowed =
          rig.light().evaluate(s.hit.p, s.hit.n, -s.dir, nullptr, nullptr).diffuse / ref;
      worst[s.object] = std::max(worst[s.object], err / (0.25 * unshadowed + 3e-3));
      sum[s.object] += err, ++n[s.object];
    }
  ASSERT_GT(n[0], 3000);
  ASSERT_GT(n[1], 3000);
  // Between nodes the position-only terms are interpolated (cosines are exact): smooth terms (1/r²,
  // tube-edge penumbrae) err by ≲ 0.3 % of the white level even where the rod's points move nonlinearly
  // with the pixel near its limbs; object shadows (four ring samples per path, a step function) are
  // interpolated across one cell, so a pixel next to a shadow step errs by up to one ring sample's share of
  // its paths: ≤ ¼ of its unshadowed light. So every pixel's error is within ¼ of its unshadowed light +
  // 0.3 % (`worst` is the largest error in units of that bound). The rod (its inside, seen through its open
  // ends, is shadowed by its rim) and the board it shadows obey the same bound; most pixels are far from a
  // shadow step, so the mean error is far below the shot noise of a well-exposed pixel (~0.7 %).
  for (int k = 0; k < 2; ++k) {
    EXPECT_LT(worst[k], 1.0) << (k ? "board" : "rod");
    EXPECT_LT(sum[k] / n[k], 3e-3) << (k ? "board" : "rod");
  }
}

// Interpolated (LightGrid) against exact lighting on the wound model's pixels that `pick` selects, every
// `step` px from `first`: the worst error in units of `shadow_share` of the pixel's unshadowed light + 0.3 %
// of the white level (a shadow step that interpolation smooths, and smooth terms), the mean error in units
// of the white level, and how many pixels were compared.
struct LightingErrors {
  double worst = 0, mean = 0;
  int n = 0;
};
LightingErrors woundLightingErrors(
    int first, int step, double shadow_share,
    const std::function<bool(const FullResolutionGrid&, int, int, const Sample&)>& pick) {
  auto setup = SceneLibrary::builtin().load("wound_model", {});
  if (!setup.ok()) return {};
  const Rig& rig = *setup->rig;
  const FullResolutionGrid g(rig, *setup->shots[0].scene);  // full resolution: the renderer's node spacing
  const double ref = g.sc.referenceIrradiance();
  LightingErrors r;
  double sum = 0;
  for (int y = first; y < g.cam.height - 8; y += step)
    for (int x = first; x < g.cam.width - 8; x += step) {
      const Sample s = g.trace(x, y);
      if (!s.valid() || !pick(g, x, y, s)) continue;
      const double e = g.sc.light(s).diffuse;
      const double unshadowed = rig.light().evaluate(s.hit.p, s.hit.n, -s.dir, nullptr, nullptr).diffuse;
      const double err = std::abs(g.grid.irradiance(s, x, y, g.sc).diffuse - e) / ref;
      r.worst = std::max(r.worst, err / (shadow_share * unshadowed / ref + 3e-3));
      sum += err, ++r.n;
    }
  r.mean = r.n ? sum / r.n : 0.0;
  return r;
}

// An object-and-view label of a sample (−1 for none).
int surfaceOf(const Sample& s) { return s.valid() ? s.object * 256 + s.view : -1; }

// The wound model's pixels of one kind, against exact lighting: at least `min_n` of them, the worst error
// below 1 in units of the bound woundLightingErrors describes, and a small mean error.
struct WoundLightingCase {
  const char* name;
  int first, step;
  double shadow_share;
  bool (*pick)(const FullResolutionGrid&, int, int, const Sample&);
  int min_n;
  double mean_max;
};

class WoundLighting : public ::testing::TestWithParam<WoundLightingCase> {};

TEST_P(WoundLighting, InterpolationMatchesExactEvaluation) {
  const WoundLightingCase& c = GetParam();
  const LightingErrors r = woundLightingErrors(c.first, c.step, c.shadow_share, c.pick);
  ASSERT_GT(r.n, c.min_n);
  EXPECT_LT(r.worst, 1.0);
  EXPECT_LT(r.mean, c.mean_max);
}

INSTANTIATE_TEST_SUITE_P(
    LightGrid, WoundLighting,
    ::testing::Values(
        // The crater: its walls turn the normal by tens of degrees per cell and its rim is a kink, so most
        // crater pixels use the per-path weights with their own normal. Lit with the foot's own shadows.
        // Only pixels whose normal differs by > 2° from a node of their cell (the per-path cases). Bounds as
        // on the rod (PerPathInterpolationOnAFastCurvingSurfaceMatchesExactEvaluation): within ¼ of the
        // unshadowed light + 0.3 % everywhere, and a small mean. Interpolating the irradiance itself across
        // the crater's kinked rim, with the nodes' normals, would err by the cosine difference across the
        // kink (tens of percent).
        WoundLightingCase{"Crater", 1, 3, 0.25,
                          [](const FullResolutionGrid& g, int x, int y, const Sample& s) {
                            if (s.view != 0) return false;
                            const Sample c = g.trace(8.0 * std::floor(x / 8.0), 8.0 * std::floor(y / 8.0));
                            return !(c.valid() && c.object == s.object && c.hit.n.dot(s.hit.n) >= 0.9994);
                          },
                          2000, 3e-3},
        // The dome, every fifth pixel of the centre view, with the crater's bounds: its pixels interpolate
        // the irradiance of nodes within 2° of their normal, and the nodes' per-path weights with their own
        // normal where it turns faster (towards the limbs and the crater rim). Away from shadow steps the
        // error is that of interpolating smooth terms: far below the shot noise.
        WoundLightingCase{
            "Dome", 2, 5, 0.25,
            [](const FullResolutionGrid&, int, int, const Sample& s) { return s.view == 0 && s.object == 0; },
            50000, 1e-3},
        // Cells that the foot's silhouette or a view boundary crosses: their pixels interpolate from the
        // exact nodes of the half-pitch sub-cell around them (or, with three corners on their surface, from
        // the cell). The foot shadows the gypsum base right at its silhouette, so these pixels are where the
        // object shadows are, and the exact reference casts them from four ring points (steps of ¼ of a
        // path's light each), which the interpolation smooths over ≤ 4 px: within half of a pixel's
        // unshadowed light (two steps crowding into one span) + 0.3 %, and a mean error below a third of the
        // shot noise at white (0.7 %).
        WoundLightingCase{"BoundaryCells", 1, 2, 0.5,
                          [](const FullResolutionGrid& g, int x, int y, const Sample&) {
                            const double cx = 8.0 * std::floor(x / 8.0), cy = 8.0 * std::floor(y / 8.0);
                            const int c0 = surfaceOf(g.trace(cx, cy));
                            return c0 != surfaceOf(g.trace(cx + 8, cy)) ||
                                   c0 != surfaceOf(g.trace(cx, cy + 8)) ||
                                   c0 != surfaceOf(g.trace(cx + 8, cy + 8));
                          },
                          20000, 2e-3}),
    [](const ::testing::TestParamInfo<WoundLightingCase>& info) { return std::string(info.param.name); });

// Shadow rays from a point on a supporting plane of its object (the dome, Hit::on_hull) skip that object.
// The light must be exactly what testing every shadow ray gives — across the crater too, whose walls
// shadow its floor (points there are not on the hull), and with the rim's shadows present.
TEST(LightModel, ShadowRaysSkippingTheHullObjectGiveTheSameLight) {
  auto setup = SceneLibrary::builtin().load("wound_model", {});
  ASSERT_TRUE(setup.ok()) << setup.status();
  const Rig& rig = *setup->rig;
  const Scene& scene = *setup->shots[0].scene;
  const CameraModel cam = scaledCamera(rig.config().dslr.camera, cv::Size(1072, 712));
  const PixelRayMap rays(cam);
  const Tracer tracer(rig, scene);
  int on_hull = 0, off_hull = 0, shadowed = 0;
  for (int y = 0; y < cam.height; y += 2)
    for (int x = 0; x < cam.width; x += 2) {
      const Vec3 d = rays.ray(x, y);
      const Sample s = tracer.trace(Vec3::Zero(), d, d.z());
      if (!s.valid() || s.object != 0) continue;
      (s.hit.on_hull ? on_hull : off_hull)++;
      PathSet with, without;
      const Irradiance a = rig.light().evaluate(s.hit.p, s.hit.n, -s.dir, &scene, nullptr, &with,
                                                s.hit.on_hull ? s.object : -1);
      const Irradiance b = rig.light().evaluate(s.hit.p, s.hit.n, -s.dir, &scene, nullptr, &without, -1);
      ASSERT_EQ(a.diffuse, b.diffuse) << x << "," << y;
      ASSERT_EQ(with.full, without.full);
      ASSERT_EQ(with.partial, without.partial);
      const double open = rig.light().evaluate(s.hit.p, s.hit.n, -s.dir, nullptr, nullptr).diffuse;
      if (b.diffuse < open) ++shadowed;
    }
  EXPECT_GT(on_hull, 20000);  // the dome
  EXPECT_GT(off_hull, 500);   // the crater
  EXPECT_GT(shadowed, 50);    // shadows were there to lose
}

}  // namespace
}  // namespace mvhsi::sim
