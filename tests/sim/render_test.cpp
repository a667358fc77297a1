// SPDX-License-Identifier: Apache-2.0
// End-to-end DSLR renders against closed forms: where features appear, straight lines, radiometry, noise.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/dslr_renderer.h"
#include "sim/rig.h"
#include "sim/scene.h"
#include "sim/scene_library.h"
#include "sim/tracer.h"
#include "test_util.h"

namespace mvhsi::sim {
namespace {

// Quarter-size renders keep the suite fast; the mirror geometry is unchanged (intrinsics scale).
const cv::Size kSmall(1072, 712);

// A white board facing the camera at z with one black printed square of side `side` centred at (x, y):
// the square's outline comes from the analytically box-filtered checker (exact area coverage).
std::shared_ptr<Scene> dotScene(const Vec3& centre, double side, bool with_dot) {
  auto s = std::make_shared<Scene>();
  Material m = testing::flatMaterial(0.8);
  if (with_dot) {
    m.checker.square_mm = side;
    m.checker.squares_x = m.checker.squares_y = 1;  // one (black) square, the rest is white margin
    m.checker.black = 0.05;
    m.checker.white = 0.8;
    m.checker.origin = Vec2(side / 2, side / 2);  // square spans [−side/2, side/2]² around the local origin
  }
  const int mi = s->addMaterial(m);
  s->addObject("board", std::make_unique<RectShape>(Mat3::Identity(), centre, -60, 60, -60, 60), mi);
  return s;
}

// Centroid of the dot's "darkness" 1 − pattern/white (green channel), inside a window.
Vec2 dotCentroid(const cv::Mat& pattern, const cv::Mat& white, const Vec2& around, int half) {
  double sw = 0, sx = 0, sy = 0;
  for (int y = int(around.y()) - half; y <= int(around.y()) + half; ++y)
    for (int x = int(around.x()) - half; x <= int(around.x()) + half; ++x) {
      if (x < 0 || y < 0 || x >= pattern.cols || y >= pattern.rows) continue;
      const double w = 1.0 - pattern.at<cv::Vec3f>(y, x)[1] / white.at<cv::Vec3f>(y, x)[1];
      sw += w;
      sx += w * x;
      sy += w * y;
    }
  return Vec2(sx / sw, sy / sw);
}

// What that pixel centroid must be for an ideal sensor: pixel i integrates [i−½, i+½], so the centroid of
// box-filtered samples is ∫ round(x) dA / A over the dot's image (not ∫ x dA / A: the two differ by up to
// ~0.005 px for a 10 px dot). The image of the dot (side `side` centred at c, facing the camera) is the
// polygon of its outline mapped through `to_pixel` (8 points per side follow any curvature), and
// ∫ round(x) dA = Σ_i i·area(polygon ∩ column i), by clipping. Independent of the renderer's code.
using Polygon = std::vector<Vec2>;
Polygon clipHalf(const Polygon& in, int axis, double bound, bool keep_above) {
  Polygon out;
  for (size_t k = 0; k < in.size(); ++k) {
    const Vec2& p = in[k];
    const Vec2& q = in[(k + 1) % in.size()];
    const double fp = keep_above ? p[axis] - bound : bound - p[axis];
    const double fq = keep_above ? q[axis] - bound : bound - q[axis];
    if (fp >= 0) out.push_back(p);
    if ((fp >= 0) != (fq >= 0)) out.push_back(p + (q - p) * (fp / (fp - fq)));
  }
  return out;
}
double polygonArea(const Polygon& p) {
  double a = 0;
  for (size_t k = 0; k < p.size(); ++k)
    a += p[k].x() * p[(k + 1) % p.size()].y() - p[(k + 1) % p.size()].x() * p[k].y();
  return 0.5 * std::abs(a);
}
template <typename F>
Vec2 expectedPixelCentroid(const Vec3& c, double side, F to_pixel) {
  Polygon poly;
  const Vec3 corner[4] = {c + Vec3(-side / 2, -side / 2, 0), c + Vec3(side / 2, -side / 2, 0),
                          c + Vec3(side / 2, side / 2, 0), c + Vec3(-side / 2, side / 2, 0)};
  for (int k = 0; k < 4; ++k)
    for (int t = 0; t < 8; ++t)
      poly.push_back(to_pixel(corner[k] + (corner[(k + 1) % 4] - corner[k]) * (t / 8.0)));
  Vec2 out;
  for (int axis = 0; axis < 2; ++axis) {
    double lo = 1e9, hi = -1e9;
    for (const auto& v : poly) {
      lo = std::min(lo, v[axis]);
      hi = std::max(hi, v[axis]);
    }
    double sa = 0, sw = 0;
    for (int i = int(std::floor(lo)) - 1; i <= int(std::ceil(hi)) + 1; ++i) {
      const double a = polygonArea(clipHalf(clipHalf(poly, axis, i - 0.5, true), axis, i + 0.5, false));
      sa += a;
      sw += a * i;
    }
    out[axis] = sw / sa;
  }
  return out;
}

DslrShot renderClean(const Rig& rig, const Scene& scene, cv::Size size = kSmall) {
  DslrShotOptions o;
  o.keep_radiance = true;
  o.size = size;
  auto shot = renderDslr(rig, scene, o);
  EXPECT_TRUE(shot.ok()) << shot.status();
  return *shot;
}

TEST(DslrRender, AxisPointImagesAtThePrincipalPoint) {
  // A printed dot centred on the optical axis images symmetrically about the principal point (distortion
  // is radially symmetric about it; tangential terms move a 2 mm dot by ~1e-8 px). Its pixel centroid is
  // the principal point up to the box-filter term of expectedPixelCentroid, which is computed exactly.
  const Rig rig(testing::rigConfig(testing::clean()));
  const DslrShot a = renderClean(rig, *dotScene(Vec3(0, 0, 172), 2.0, true));
  const DslrShot b = renderClean(rig, *dotScene(Vec3(0, 0, 172), 2.0, false));
  const Vec2 c = dotCentroid(a.radiance, b.radiance, Vec2(a.camera.cx, a.camera.cy), 12);
  const Vec2 e = expectedPixelCentroid(Vec3(0, 0, 172), 2.0, [&](const Vec3& q) {
    Vec2 px;
    a.camera.project(q, &px);
    return px;
  });
  EXPECT_NEAR(e.x(), a.camera.cx, 0.01);  // the box-filter term is small…
  EXPECT_NEAR(e.y(), a.camera.cy, 0.01);
  // …and the render reproduces the exact expectation: coverage is exact, so only float rounding and the
  // 600² quadrature of the expectation (~1e-4 px) remain.
  EXPECT_NEAR(c.x(), e.x(), 5e-4);
  EXPECT_NEAR(c.y(), e.y(), 5e-4);
}

TEST(DslrRender, MirrorViewsShowTheAnalyticReflection) {
  const RigConfig cfg = testing::rigConfig(testing::clean());
  const Rig rig(cfg);
  // y = 0.5 mm: inside the strips the (sensor-cut) top and bottom views see, y ∈ [−4.1, 4.1] mm.
  const Vec3 p(6.0, 0.5, 172.0);
  const DslrShot a = renderClean(rig, *dotScene(p, 1.5, true));
  const DslrShot b = renderClean(rig, *dotScene(p, 1.5, false));
  int views = 0;
  for (int m = -1; m < 4; ++m) {
    // Reflection in the true mirror plane n·X = d, written out here: X' = X − 2(n·X − d)n.
    auto reflect = [&](const Vec3& x) {
      if (m < 0) return x;
      const Plane& pl = rig.tube().mirror(m);
      return Vec3(x - 2.0 * (pl.n.dot(x) - pl.d) * pl.n);
    };
    auto to_pixel = [&](const Vec3& q) {
      Vec2 px;
      a.camera.project(reflect(q), &px);
      return px;
    };
    const Vec2 px = to_pixel(p);
    if (px.x() < 12 || px.y() < 12 || px.x() > kSmall.width - 13 || px.y() > kSmall.height - 13) continue;
    ++views;
    const Vec2 c = dotCentroid(a.radiance, b.radiance, px, 9);
    const Vec2 e = expectedPixelCentroid(p, 1.5, to_pixel);
    EXPECT_NEAR(c.x(), e.x(), 1e-3) << "view " << m + 1;
    EXPECT_NEAR(c.y(), e.y(), 1e-3) << "view " << m + 1;
    EXPECT_NEAR(c.x(), px.x(), 0.02) << "view " << m + 1;  // and it is where the reflection is
    EXPECT_NEAR(c.y(), px.y(), 0.02) << "view " << m + 1;
  }
  EXPECT_EQ(views, 5);
}

// Average edge position along each row of a ratio image (pattern / white), by the exact area integral of
// the box-filtered coverage; returns the RMS deviation from the best straight line.
double edgeStraightness(const cv::Mat& pattern, const cv::Mat& white, int y0, int y1, int x_start,
                        double black, int* rows_used) {
  auto cov = [&](int x, int y) {
    const double r = pattern.at<cv::Vec3f>(y, x)[1] / white.at<cv::Vec3f>(y, x)[1];
    return (r - black) / (1.0 - black);  // 0 on the black side (left), 1 on the white side
  };
  std::vector<double> ys, xs;
  int xc = x_start;
  for (int y = y0; y < y1; ++y) {
    // Follow the edge: the 0.5 crossing nearest the previous row's.
    int best = -1;
    for (int d = 0; d <= 30 && best < 0; ++d)
      for (int x : {xc - d, xc + d})
        if (x > 0 && x + 1 < pattern.cols && cov(x, y) < 0.5 && cov(x + 1, y) >= 0.5) best = x;
    if (best < 0) continue;
    xc = best;
    const int xb = xc + 10;
    double sum = 0;
    for (int x = xc - 10; x <= xb; ++x) sum += cov(x, y);
    ys.push_back(y);
    xs.push_back(xb + 0.5 - sum);  // white on the right: edge = right end − white coverage
  }
  const int n = int(ys.size());
  double sy = 0, sx = 0, syy = 0, sxy = 0;
  for (int i = 0; i < n; ++i) {
    sy += ys[i];
    sx += xs[i];
    syy += ys[i] * ys[i];
    sxy += xs[i] * ys[i];
  }
  const double b = (n * sxy - sy * sx) / (n * syy - sy * sy), a = (sx - b * sy) / n;
  double rms = 0;
  for (int i = 0; i < n; ++i) rms += std::pow(xs[i] - (a + b * ys[i]), 2);
  *rows_used = n;
  return std::sqrt(rms / n);
}

double straightness(bool distortion, int* rows) {
  std::map<std::string, std::string> o = {{"realism.clean", "true"}};
  if (!distortion)
    o.insert({{"dslr.k1", "0"}, {"dslr.k2", "0"}, {"dslr.k3", "0"}, {"dslr.p1", "0"}, {"dslr.p2", "0"}});
  const Rig rig(testing::rigConfig(o));
  // A board with one straight black/white edge, rolled 8°, 12 mm right of the axis in the centre view.
  const double roll = 8.0 * M_PI / 180;
  const Mat3 r = Eigen::AngleAxisd(roll, Vec3::UnitZ()).toRotationMatrix();
  auto make = [&](bool pattern) {
    auto s = std::make_shared<Scene>();
    Material m = testing::flatMaterial(0.8);
    if (pattern) {
      m.checker.square_mm = 100;
      m.checker.squares_x = 2;
      m.checker.squares_y = 1;
      m.checker.black = 0.1;
      m.checker.white = 0.8;
    }
    const int mi = s->addMaterial(m);
    s->addObject("board", std::make_unique<RectShape>(r, Vec3(12, 60, 172), -100, 100, -100, 0), mi);
    return s;
  };
  const DslrShot a = renderClean(rig, *make(true)), b = renderClean(rig, *make(false));
  // Start where the board's u = 0 line (through (12, 60) rolled 8°) crosses the top row of the window.
  const int y0 = int(a.camera.cy) - 150, y1 = int(a.camera.cy) + 150;  // inside the centre view
  const double yt = (y0 - a.camera.cy) / a.camera.fy * 172.0;
  Vec2 px;
  a.camera.project(Vec3(12 + (yt - 60) * std::tan(-roll), yt, 172), &px);
  return edgeStraightness(a.radiance, b.radiance, y0, y1, int(px.x()), 0.1 / 0.8, rows);
}

TEST(DslrRender, ZeroDistortionRendersStraightLines) {
  int rows = 0;
  const double rms = straightness(false, &rows);
  EXPECT_GT(rows, 250);
  // Exact area coverage leaves only float rounding of the radiance (1e-7 relative × 50 px): ≪ 0.001 px.
  EXPECT_LT(rms, 1e-3);
  // The same edge with the lens's distortion bends by ~0.1 px over these 300 rows: the check can fail.
  const double bent = straightness(true, &rows);
  EXPECT_GT(bent, 20 * rms);
  EXPECT_GT(bent, 0.01);
}

TEST(DslrRender, ReflectedViewIsDimmerByTheMirrorReflectivity) {
  const RigConfig cfg = testing::rigConfig({{"realism.clean", "true"}});
  const Rig rig(cfg);
  const Vec3 p(3.0, 2.0, 172.0);
  auto scene = std::make_shared<Scene>();
  const int mi = scene->addMaterial(testing::flatMaterial(0.8));
  scene->addObject("board", std::make_unique<RectShape>(Mat3::Identity(), Vec3(0, 0, 172), -60, 60, -60, 60),
                   mi);
  const DslrShot shot = renderClean(rig, *scene);
  Vec2 direct, mirrored;
  ASSERT_TRUE(shot.camera.project(p, &direct));
  ASSERT_TRUE(shot.camera.project(rig.tube().mirror(kLeft).reflectPoint(p), &mirrored));
  // Same surface point, same irradiance, Lambertian: the radiance ratio is the reflectivity. The two
  // pixels sample P within ±0.5 px (±0.03 mm), where irradiance changes < 1e-4; lighting interpolation adds
  // < 1e-3 (LightGrid test).
  const double a = shot.radiance.at<cv::Vec3f>(int(std::lround(direct.y())), int(std::lround(direct.x())))[1];
  const double b =
      shot.radiance.at<cv::Vec3f>(int(std::lround(mirrored.y())), int(std::lround(mirrored.x())))[1];
  EXPECT_NEAR(b / a, cfg.tube.reflectivity, 2e-3);
}

TEST(DslrRender, NoiseIsDeterministicPerSeedAndHasTheModelledVariance) {
  const Rig rig(testing::rigConfig({{"dslr.defocus", "false"},
                                    {"dslr.lens_blur_px", "0"},
                                    {"dslr.diffraction", "false"},
                                    {"realism.paper_grain", "false"},
                                    {"dslr.vignetting", "false"}}));
  auto scene = std::make_shared<Scene>();
  scene->addObject("board",
                   std::make_unique<RectShape>(Mat3::Identity(), Vec3(0, 0, 170.3), -80, 80, -80, 80),
                   scene->addMaterial(testing::flatMaterial(0.5)));
  DslrShotOptions o;
  o.size = cv::Size(536, 356);
  o.sixteen_bit = true;
  o.keep_radiance = true;
  o.seed = 42;
  auto a = renderDslr(rig, *scene, o), b = renderDslr(rig, *scene, o);
  o.seed = 43;
  auto c = renderDslr(rig, *scene, o);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(cv::norm(a->image, b->image, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a->image, c->image, cv::NORM_INF), 0.0);
  // Variance of (a − c) in the centre: two independent realisations, so 2·(e + σr²)·(DN/e)².
  const DslrConfig& d = rig.config().dslr;
  const double dn_per_e = 4095.0 / d.full_well_e;
  double s = 0, s2 = 0, pred = 0;
  int n = 0;
  for (int y = 150; y < 206; ++y)
    for (int x = 240; x < 296; ++x) {
      const double diff =
          (double(a->image.at<cv::Vec3w>(y, x)[1]) - double(c->image.at<cv::Vec3w>(y, x)[1])) * 4095.0 /
          65535.0;
      s += diff;
      s2 += diff * diff;
      const double e = a->radiance.at<cv::Vec3f>(y, x)[1] * d.white_level * d.full_well_e;
      pred += 2.0 * (e + d.read_noise_e * d.read_noise_e) * dn_per_e * dn_per_e + 2.0 / 12.0;
      ++n;
    }
  const double var = s2 / n - (s / n) * (s / n);
  // 3136 samples: the variance estimate has a relative standard error √(2/n) ≈ 2.5 %; allow 4σ.
  EXPECT_NEAR(var / (pred / n), 1.0, 0.1);
}

TEST(DslrRender, EveryTruthSampleIsTheExactHitOfItsPixelRay) {
  // On a plane, odd pixels and odd rows are interpolated from their traced neighbours, not traced: they
  // must still lie on the plane at the hit of their own pixel ray, to far better than any metrology bar
  // (0.002 px). The offset is the second-order term of the plane's projective map over ±1 px, so it
  // scales with the pixel footprint squared (this quarter-size image: 16× the full-size offset).
  // On a curved surface (cylinder) every pixel is traced: equal to the exact hit to rounding.
  const Rig rig(testing::rigConfig(testing::clean()));
  auto scene = std::make_shared<Scene>();
  const int mi = scene->addMaterial(testing::flatMaterial(0.7));
  const Mat3 tilt = Eigen::AngleAxisd(0.35, Vec3(1, 0.4, 0).normalized()).toRotationMatrix();
  scene->addObject("plane", std::make_unique<RectShape>(tilt, Vec3(-12, 0, 175), -30, 30, -40, 40), mi);
  scene->addObject(
      "cylinder",
      std::make_unique<CylinderShape>(Vec3(20, 0, 190), Vec3(0, 1, 0), Vec3(0, 0, -1), 28.85, -40, 40), mi);
  DslrShotOptions o;
  o.size = kSmall;
  auto shot = renderDslr(rig, *scene, o);
  ASSERT_TRUE(shot.ok()) << shot.status();
  const Tracer tracer(rig, *scene);
  const PixelRayMap rays(shot->camera);
  double worst_plane = 0, worst_cyl = 0;
  int n_plane = 0, n_cyl = 0;
  for (int y = 0; y < kSmall.height; y += 3) {
    for (int x = 0; x < kSmall.width; ++x) {
      const Vec3 d = rays.ray(x, y);
      const Sample s = tracer.trace(Vec3::Zero(), d, d.z());
      const uint8_t obj = shot->object_id.at<uint8_t>(y, x);
      ASSERT_EQ(obj, uint8_t(s.valid() ? s.object + 1 : 0)) << x << "," << y;
      if (!s.valid()) continue;
      const cv::Vec3f p = shot->point.at<cv::Vec3f>(y, x);
      const double err = (Vec3(p[0], p[1], p[2]) - s.hit.p).norm();
      (s.object == 0 ? worst_plane : worst_cyl) = std::max(s.object == 0 ? worst_plane : worst_cyl, err);
      ++(s.object == 0 ? n_plane : n_cyl);
    }
  }
  ASSERT_GT(n_plane, 10000);
  ASSERT_GT(n_cyl, 10000);
  // One pixel's footprint on the plane (~175 mm away; the mirror views see it farther and more obliquely,
  // which only enlarges their footprint). Float storage of ~200 mm coordinates rounds to ~1e-5 mm.
  const double footprint_mm = 175.0 / shot->camera.fx;
  EXPECT_LT(worst_plane, 0.002 * footprint_mm);
  EXPECT_LT(worst_cyl, 3e-5);
}

// The wound scene's foot (dome and crater) is a smooth curved surface: its odd pixels and rows are the cubic
// midpoints of their traced neighbours projected onto the surface (midpointOnCurve), so their truth must lie
// at the hit of their own pixel ray to the planes' bar: 0.002 of a pixel's footprint (their displacement is
// the pixel → surface map's fourth-order term; far below any metrology bar). Every pixel is checked, so the
// silhouettes, the crater's rim and the grazing limbs, where they are traced instead, are covered too.
TEST(DslrRender, InterpolatedWoundSamplesLieAtTheHitOfTheirOwnPixelRay) {
  auto setup = SceneLibrary::builtin().load("wound_model", {});
  ASSERT_TRUE(setup.ok()) << setup.status();
  const Scene& scene = *setup->shots[0].scene;
  DslrShotOptions o;
  o.size = kSmall;
  auto shot = renderDslr(*setup->rig, scene, o);
  ASSERT_TRUE(shot.ok()) << shot.status();
  const Tracer tracer(*setup->rig, scene);
  const PixelRayMap rays(shot->camera);
  double worst[2] = {0, 0};  // dome, crater: error in pixel footprints
  int n[2] = {0, 0}, moved = 0;
  for (int y = 0; y < kSmall.height; ++y) {
    for (int x = 0; x < kSmall.width; ++x) {
      const Vec3 d = rays.ray(x, y);
      const Sample s = tracer.trace(Vec3::Zero(), d, d.z());
      ASSERT_EQ(shot->object_id.at<uint8_t>(y, x), uint8_t(s.valid() ? s.object + 1 : 0)) << x << "," << y;
      if (!s.valid() || s.object != 0 || s.hit.patch > WoundSurfaceShape::kCrater) continue;
      const cv::Vec3f p = shot->point.at<cv::Vec3f>(y, x);
      const cv::Vec3f pe(float(s.hit.p.x()), float(s.hit.p.y()), float(s.hit.p.z()));
      if (p != pe) ++moved;  // not the traced sample (to float rounding)
      const double footprint_mm = s.unfolded_z / shot->camera.fx;
      const int k = s.hit.patch;
      worst[k] = std::max(worst[k], (Vec3(p[0], p[1], p[2]) - s.hit.p).norm() / footprint_mm);
      ++n[k];
      // Its normal is the surface's at the truth point (to float storage of the point: ~1e-5 mm on walls
      // curving by ≤ 1/mm).
      const cv::Vec3f nt = shot->normal.at<cv::Vec3f>(y, x);
      Hit at;
      ASSERT_TRUE(scene.objects()[0].shape->surfaceAt(Vec3(p[0], p[1], p[2]), s.dir, uint8_t(k), &at))
          << x << "," << y;
      ASSERT_LT((Vec3(nt[0], nt[1], nt[2]) - at.n).norm(), 2e-5) << x << "," << y;
    }
  }
  ASSERT_GT(n[0], 300000);
  ASSERT_GT(n[1], 20000);
  EXPECT_GT(moved, n[0] / 10);  // the interpolation is in use
  // Float storage of ~200 mm coordinates rounds to ~1e-5 mm, 5e-5 of this image's footprint.
  EXPECT_LT(worst[0], 0.002);
  EXPECT_LT(worst[1], 0.002);
}

TEST(DslrRender, AReusedRendererGivesTheSameShotsAndNeverOverwritesAnImageStillHeld) {
  const Rig rig(testing::rigConfig(testing::clean()));
  auto scene = dotScene(Vec3(0, 0, 172), 4.0, true);
  DslrShotOptions o;
  o.size = cv::Size(536, 356);
  o.seed = 7;
  DslrRenderer renderer;
  auto first = renderer.render(rig, *scene, o);
  ASSERT_TRUE(first.ok());
  const cv::Mat kept = first->image.clone();
  o.seed = 8;
  auto second = renderer.render(rig, *scene, o);  // `first` still holds its image: a new one is made
  ASSERT_TRUE(second.ok());
  EXPECT_NE(first->image.data, second->image.data);
  EXPECT_EQ(cv::norm(first->image, kept, cv::NORM_INF), 0.0);
  const uchar* second_data = second->image.data;
  second = StatusOr<DslrShot>(absl::UnknownError("dropped"));  // the caller lets go of the second image
  o.seed = 7;
  auto third = renderer.render(rig, *scene, o);  // ... so its buffer is written again
  ASSERT_TRUE(third.ok());
  EXPECT_EQ(third->image.data, second_data);
  EXPECT_EQ(cv::norm(third->image, kept, cv::NORM_INF), 0.0);  // same seed: the same shot as `first`
  auto fresh = renderDslr(rig, *scene, o);
  ASSERT_TRUE(fresh.ok());
  EXPECT_EQ(cv::norm(fresh->image, kept, cv::NORM_INF), 0.0);
}

// A renderer keeps each tissue material's scattering-blurred skin textures across shots. A series must
// still give exactly the shots fresh renders give, also when it switches to a scene with other skin (the
// same wound, another texture seed) and back.
TEST(DslrRender, AReusedRendererKeepsSkinTexturesOnlyForTheSameSkin) {
  auto a = SceneLibrary::builtin().load("wound_model", {});
  auto b = SceneLibrary::builtin().load("wound_model", {{"seed", "5"}});
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  DslrShotOptions o;
  o.size = cv::Size(536, 356);
  o.truth = false;
  DslrRenderer renderer;
  std::vector<cv::Mat> images;
  for (const SceneSetup* s : {&*a, &*b, &*a}) {
    auto kept = renderer.render(*s->rig, *s->shots[0].scene, o);
    auto fresh = renderDslr(*s->rig, *s->shots[0].scene, o);
    ASSERT_TRUE(kept.ok() && fresh.ok());
    EXPECT_EQ(cv::norm(kept->image, fresh->image, cv::NORM_INF), 0.0) << "shot " << images.size();
    images.push_back(kept->image.clone());
  }
  EXPECT_GT(cv::norm(images[0], images[1], cv::NORM_L1), 0.0);  // the two skins differ
}

}  // namespace
}  // namespace mvhsi::sim
