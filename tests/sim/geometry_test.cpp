// SPDX-License-Identifier: Apache-2.0
// Geometry of the simulated rig against closed forms written here, independently of the renderer's code.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "sim/camera_model.h"
#include "sim/checker_coverage.h"
#include "sim/mirror_tube.h"
#include "sim/rig.h"
#include "sim/scene.h"
#include "sim/tracer.h"
#include "test_util.h"

namespace mvhsi::sim {
namespace {

CameraModel dslrCamera() { return testing::rigConfig().dslr.camera; }

TEST(CameraModel, AxisPointProjectsToPrincipalPoint) {
  const CameraModel cam = dslrCamera();
  for (double z : {50.0, 170.3, 1000.0}) {
    Vec2 px;
    ASSERT_TRUE(cam.project(Vec3(0, 0, z), &px));
    // Distortion vanishes at r = 0, so the axis maps exactly onto (cx, cy).
    EXPECT_DOUBLE_EQ(px.x(), cam.cx);
    EXPECT_DOUBLE_EQ(px.y(), cam.cy);
  }
  Vec3 dir;
  ASSERT_TRUE(cam.pixelRay(Vec2(cam.cx, cam.cy), &dir));
  EXPECT_NEAR(dir.x(), 0.0, 1e-15);
  EXPECT_NEAR(dir.y(), 0.0, 1e-15);
}

TEST(CameraModel, DistortionMatchesThePapersFormula) {
  const CameraModel cam = dslrCamera();
  // Paper eq. (5)–(6) with kc = [k1 k2 p1 p2 k3] written out by hand.
  const double x = 0.31, y = -0.22, r2 = x * x + y * y;
  const auto& k = cam.dist;
  const double radial = 1 + k.k1 * r2 + k.k2 * r2 * r2 + k.k3 * r2 * r2 * r2;
  const double xd = radial * x + 2 * k.p1 * x * y + k.p2 * (r2 + 2 * x * x);
  const double yd = radial * y + k.p1 * (r2 + 2 * y * y) + 2 * k.p2 * x * y;
  const Vec2 d = cam.distort(Vec2(x, y));
  EXPECT_NEAR(d.x(), xd, 1e-15);
  EXPECT_NEAR(d.y(), yd, 1e-15);
  Vec2 px;
  ASSERT_TRUE(cam.project(Vec3(x * 200, y * 200, 200), &px));
  EXPECT_NEAR(px.x(), cam.fx * xd + cam.skew * yd + cam.cx, 1e-9);
  EXPECT_NEAR(px.y(), cam.fy * yd + cam.cy, 1e-9);
}

TEST(CameraModel, InverseDistortionRoundTripsToMicroPixels) {
  const CameraModel cam = dslrCamera();
  double worst = 0;
  for (int j = -1; j <= cam.height; j += 37)
    for (int i = -1; i <= cam.width; i += 41) {
      Vec3 dir;
      ASSERT_TRUE(cam.pixelRay(Vec2(i, j), &dir)) << i << "," << j;
      Vec2 back;
      ASSERT_TRUE(cam.project(dir * 170.0, &back));
      worst = std::max(worst, (back - Vec2(i, j)).norm());
    }
  // The inverse iterates until re-distortion is within 1e-6 px.
  EXPECT_LT(worst, 1e-6);
}

TEST(CameraModel, FastRayMapAgreesWithExactInverseOverTheSensor) {
  const CameraModel cam = dslrCamera();
  const PixelRayMap map(cam);
  double worst = 0;
  for (int j = 0; j < cam.height; j += 7)
    for (int i = 0; i < cam.width; i += 7) {
      const double u = i + 0.25 * (j % 3), v = j + 0.5 * (i % 2);
      const Vec2 xn = map.normalized(u, v);
      const Vec2 px = cam.toPixel(cam.distort(xn));
      worst = std::max(worst, (px - Vec2(u, v)).norm());
    }
  EXPECT_LT(worst, 1e-6);
}

TEST(CameraModel, RejectsADistortionThatFolds) {
  CameraModel cam = dslrCamera();
  cam.dist = {-0.9, 0.0, 0.0, 0.0, 0.0};  // r_d(r) turns back inside the sensor: no real lens does this
  EXPECT_EQ(cam.validate("test").code(), absl::StatusCode::kInvalidArgument);
  cam.dist = {};
  EXPECT_TRUE(cam.validate("test").ok());
}

TEST(CylinderShape, HitsLieOnTheSurfaceToNanometres) {
  const Vec3 c(3, -2, 190), a = Vec3(0.1, 1, 0.05).normalized();
  const double r = 28.85;
  CylinderShape cyl(c, a, Vec3(0, 0, -1), r, -30, 30);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3 o(u(rng) * 5, u(rng) * 5, 0);
    const Vec3 target = c + a * (u(rng) * 25) + Vec3(u(rng), u(rng), u(rng)) * (0.98 * r);
    const Vec3 d = (target - o).normalized();
    Hit h;
    if (!cyl.intersect(o, d, 0, 1e9, &h)) continue;
    ++hits;
    const Vec3 rel = h.p - c;
    const double radial = (rel - rel.dot(a) * a).norm();
    EXPECT_NEAR(radial, r, 1e-9);
    EXPECT_NEAR((h.p - (o + h.t * d)).norm(), 0.0, 1e-9);
    EXPECT_LT(h.n.dot(d), 0.0);  // normal faces the incoming ray
  }
  EXPECT_GT(hits, 1500);
}

TEST(MirrorTube, SingleMirrorViewEqualsTheAnalyticReflection) {
  const RigConfig cfg = testing::rigConfig();
  const Rig rig(cfg);
  const CameraModel& cam = cfg.dslr.camera;
  // A plane facing the camera through the working volume, so every pixel ray ends on it.
  Scene scene;
  Material m;
  const int mi = scene.addMaterial(m);
  const int obj = scene.addObject(
      "plane", std::make_unique<RectShape>(Mat3::Identity(), Vec3(0, 0, 172), -200, 200, -200, 200), mi);
  const Tracer tracer(rig, scene);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  int checked[5] = {0, 0, 0, 0, 0};
  for (int i = 0; i < 4000; ++i) {
    const Vec3 p(u(rng) * 25, u(rng) * 25, 172);
    for (int m_idx = -1; m_idx < 4; ++m_idx) {
      Vec3 image = p;
      if (m_idx >= 0) {
        // Reflection in the true mirror plane n·X = d, written out here: P' = P − 2(n·P − d)n.
        const Plane& pl = rig.tube().mirror(m_idx);
        image = p - 2.0 * (pl.n.dot(p) - pl.d) * pl.n;
      }
      Vec2 px;
      if (!cam.project(image, &px) || px.x() < 0 || px.y() < 0 || px.x() > cam.width - 1 ||
          px.y() > cam.height - 1)
        continue;
      Vec3 dir;
      ASSERT_TRUE(cam.pixelRay(px, &dir));
      const Sample s = tracer.trace(Vec3::Zero(), dir, dir.z());
      if (!s.valid() || s.view != uint8_t(m_idx + 1)) continue;  // the point is not seen through that mirror
      ++checked[m_idx + 1];
      EXPECT_EQ(s.object, obj);
      // The pixel's ray reaches P itself (exact inverse to 1e-6 px ↔ ~5e-8 mm at this distance).
      EXPECT_NEAR((s.hit.p - p).norm(), 0.0, 1e-6) << "view " << m_idx + 1;
    }
  }
  for (int v = 0; v < 5; ++v) EXPECT_GT(checked[v], 200) << "view " << v;
}

TEST(MirrorTube, ViewTransformsAndVirtualCamerasFollowTheDocumentedConvention) {
  const RigConfig cfg = testing::rigConfig();
  const Rig rig(cfg);
  const auto j = rigTruthJson(rig);
  ASSERT_EQ(j["mirrors"].size(), 4u);
  for (const auto& v : j["views"]) {
    const int id = v["id"];
    if (id < 1 || id > 4) continue;
    const Plane& pl = rig.tube().mirror(id - 1);
    // The virtual camera centre is the reflection of the real one: 2·d·n; baseline 2d ≈ 70 mm.
    const Vec3 c(v["centre_mm"][0], v["centre_mm"][1], v["centre_mm"][2]);
    EXPECT_NEAR((c - 2.0 * pl.d * pl.n).norm(), 0.0, 1e-12);
    EXPECT_NEAR(double(v["baseline_mm"]), 2.0 * pl.d, 1e-12);
    EXPECT_NEAR(double(v["baseline_mm"]), 70.0, 1.0);
    EXPECT_NEAR(double(v["det"]), -1.0, 1e-12);
    EXPECT_NEAR(double(v["flipped"]["det"]), 1.0, 1e-12);
    // The flipped virtual camera (proper pose R, t and flipped intrinsics) sees a point where the flipped
    // mirror view shows it: u' = W−1−u (left/right) or v' = H−1−v (top/bottom).
    Mat3 r;
    Vec3 t;
    for (int a = 0; a < 3; ++a) {
      t[a] = v["flipped"]["t"][a];
      for (int b = 0; b < 3; ++b) r(a, b) = v["flipped"]["R"][a][b];
    }
    const auto& fc = v["flipped_camera"];
    CameraModel flipped;
    flipped.width = fc["width"];
    flipped.height = fc["height"];
    flipped.fx = fc["fx"];
    flipped.fy = fc["fy"];
    flipped.cx = fc["cx"];
    flipped.cy = fc["cy"];
    flipped.skew = fc["skew"];
    flipped.dist = {fc["dist"][0], fc["dist"][1], fc["dist"][2], fc["dist"][3], fc["dist"][4]};
    const Vec3 p(4.0, -3.0, 175.0);
    Vec2 mirror_px, flipped_px;
    ASSERT_TRUE(cfg.dslr.camera.project(pl.reflectPoint(p), &mirror_px));
    ASSERT_TRUE(flipped.project(r * p + t, &flipped_px));
    const bool horizontal = v["image_flip"] == "horizontal";
    const Vec2 expect = horizontal ? Vec2(cfg.dslr.camera.width - 1 - mirror_px.x(), mirror_px.y())
                                   : Vec2(mirror_px.x(), cfg.dslr.camera.height - 1 - mirror_px.y());
    EXPECT_NEAR((flipped_px - expect).norm(), 0.0, 1e-9) << v["name"];
  }
}

TEST(MirrorTube, ImageFlipLabelMatchesTheAppliedFlip) {
  const Rig rig(testing::rigConfig());
  const auto j = rigTruthJson(rig);
  int checked = 0;
  for (const auto& v : j["views"]) {
    const std::string flip = v["image_flip"];
    if (int(v["bounces"]) == 0) {
      EXPECT_EQ(flip, "none");
      continue;
    }
    // The label must describe F = flipped·M⁻¹ (diag(±1, ±1, 1)): "none" exactly when F = I.
    Mat3 m, f;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        m(a, b) = v["M"][a][b];
        f(a, b) = v["flipped"]["R"][a][b];
      }
    const Mat3 flip_matrix = f * m.inverse();
    const bool fx = flip_matrix(0, 0) < 0, fy = flip_matrix(1, 1) < 0;
    EXPECT_EQ(flip, fx && fy ? "both" : fx ? "horizontal" : fy ? "vertical" : "none") << v["name"];
    const int id = v["id"];
    if (id == 6 || id == 9 || id == 16 || id == 19) {
      EXPECT_EQ(flip, "none") << v["name"];
    }
    ++checked;
  }
  EXPECT_GE(checked, 8);
}

TEST(MirrorTube, MisalignmentTiltsTheMirrorsByTheConfiguredAngles) {
  RigConfig cfg = testing::rigConfig({{"tube.tilt_x_mrad", "0"},
                                      {"tube.tilt_y_mrad", "0"},
                                      {"tube.roll_mrad", "0"},
                                      {"tube.offset_x_mm", "0"},
                                      {"tube.offset_y_mm", "0"}});
  const Rig rig(cfg);
  // Without tube-level misalignment the camera frame is the tube frame: the right mirror's normal is
  // (cos p·cos τ, cos p·sin τ, sin p) for twist τ and pitch p.
  const double tw = cfg.tube.mirrors[kRight].twist_mrad * 1e-3,
               pi = cfg.tube.mirrors[kRight].pitch_mrad * 1e-3;
  const Vec3 n = rig.tube().mirror(kRight).n;
  EXPECT_NEAR(n.x(), std::cos(pi) * std::cos(tw), 1e-12);
  EXPECT_NEAR(n.y(), std::cos(pi) * std::sin(tw), 1e-12);
  EXPECT_NEAR(n.z(), std::sin(pi), 1e-12);
  // Distance: the mirror pivots about its mid-length line at 35 mm + offset.
  const double zmid = cfg.tube.camera_to_tube_mm + 0.5 * cfg.tube.length_mm;
  const Vec3 pivot = (35.0 + cfg.tube.mirrors[kRight].offset_mm) * Vec3(std::cos(tw), std::sin(tw), 0) +
                     zmid * Vec3::UnitZ();
  EXPECT_NEAR(rig.tube().mirror(kRight).signedDistance(pivot), 0.0, 1e-12);
}

TEST(MirrorTube, ReflectionObeysTheMirrorLaw) {
  const Rig rig(testing::rigConfig());
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  for (int i = 0; i < 1000; ++i) {
    const Vec3 d = Vec3(u(rng), u(rng) * 0.66, 1).normalized();
    const TubePath path = rig.tube().trace(Vec3::Zero(), d, 2);
    ASSERT_TRUE(path.exited);
    // Unfolding: applying the view's mirror sequence to the exit ray must give the straight camera ray.
    int8_t ms[2] = {path.mirror[0], path.mirror[1]};
    Mat3 m;
    Vec3 t;
    rig.tube().viewTransform(ms, path.bounces, &m, &t);
    const Vec3 unfolded = m * path.point + t;
    EXPECT_NEAR((unfolded - path.length * d).norm(), 0.0, 1e-9);
    EXPECT_NEAR((m * path.dir - d).norm(), 0.0, 1e-12);
  }
}

TEST(CheckerCoverage, ExactAreaMatchesBruteForceSupersampling) {
  Checker c;
  c.square_mm = 1.0;
  c.squares_x = c.squares_y = 40;
  c.black = 0.1;
  c.white = 0.9;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  double worst = 0;
  for (int i = 0; i < 400; ++i) {
    Eigen::Matrix2d j;
    j << 0.1 + 0.6 * u(rng), 0.5 * (u(rng) - 0.5), 0.5 * (u(rng) - 0.5), 0.1 + 0.6 * u(rng);
    const Vec2 uv(5 + 20 * u(rng), 5 + 20 * u(rng));
    double brute = 0;
    const int n = 400;
    for (int b = 0; b < n; ++b)
      for (int a = 0; a < n; ++a) brute += c.at(uv + j * Vec2((a + 0.5) / n - 0.5, (b + 0.5) / n - 0.5));
    brute /= double(n) * n;
    worst = std::max(worst, std::abs(checkerCoverage(c, uv, j) - brute));
  }
  // Brute force with 400² samples resolves area to ~(0.8/400)·edge length: < 5e-3 of the contrast 0.8.
  EXPECT_LT(worst, 4e-3);
}

// Brute force for the wound surface: the first point along the ray inside the solid {(x/ax)²+(y/ay)² ≤ ρmax²,
// height(x, y) ≤ z ≤ zmax} (local frame), found by fine uniform sampling then bisection. Independent of the
// safe-step march in WoundSurfaceShape::intersect; only height() is shared.
bool bruteWoundHit(const WoundSurfaceShape& w, const Vec3& o, const Vec3& d, double t_min, double t_max,
                   double* t_hit) {
  const WoundGeometry& g = w.geometry();
  const double zmax = g.az * (1.0 - std::sqrt(1.0 - g.rho_max * g.rho_max)) + g.depth;
  const Vec3 ol = w.rotation().transpose() * (o - w.origin()), dl = w.rotation().transpose() * d;
  auto inside = [&](double s) {
    const Vec3 p = ol + s * dl;
    const double r2 = (p.x() / g.ax) * (p.x() / g.ax) + (p.y() / g.ay) * (p.y() / g.ay);
    return r2 <= g.rho_max * g.rho_max && p.z() <= zmax && p.z() >= w.height(p.x(), p.y());
  };
  constexpr double kStep = 2e-3;  // mm; the surface features are millimetres wide
  double prev = t_min;
  for (double s = t_min + kStep; s < t_max + kStep; s += kStep) {
    const double sc = std::min(s, t_max);
    if (inside(sc)) {
      double a = prev, b = sc;
      while (b - a > 1e-12) {
        const double m = 0.5 * (a + b);
        (inside(m) ? b : a) = m;
      }
      *t_hit = b;
      return true;
    }
    prev = sc;
  }
  return false;
}

// The wound surface both tests below use: the default crater (9×6 mm, 3 mm deep, exponent 4, rotated 0.3 rad)
// off the dome's apex, the dome tilted.
class WoundShapeTest : public ::testing::Test {
 protected:
  WoundGeometry g = [] {
    WoundGeometry g;
    g.cx = 6;
    g.cy = -4;
    return g;
  }();
  Mat3 r =
      (Eigen::AngleAxisd(0.2, Vec3::UnitX()) * Eigen::AngleAxisd(-0.15, Vec3::UnitY())).toRotationMatrix();
  Vec3 origin{3, -2, 170};
  WoundSurfaceShape w{r, origin, g};
};

// Whether intersect() and the brute force agree on a hit, and on where it is.
bool intersectAgreesWithBruteForce(const WoundSurfaceShape& w, const Vec3& o, const Vec3& d, double t_min,
                                   double t_max, double brute_t_max, const std::string& what) {
  Hit h;
  double tb = 0;
  const bool got = w.intersect(o, d, t_min, t_max, &h);
  const bool want = bruteWoundHit(w, o, d, t_min, brute_t_max, &tb);
  EXPECT_EQ(got, want) << what;
  if (got && want) {
    EXPECT_NEAR(h.t, tb, 1e-8) << what;
  }
  return got;
}

TEST_F(WoundShapeTest, SafeStepMarchEqualsBruteForceOnRandomRays) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  auto toWorld = [&](const Vec3& local) { return Vec3(r * local + origin); };
  const double c = std::cos(g.angle_rad), sn = std::sin(g.angle_rad);
  auto craterPoint = [&](double scale) {  // local (x, y) in the crater footprint (scale 1) or around it
    const double a = g.wa * scale * u(rng), b = g.wb * scale * u(rng);
    return Vec2(g.cx + c * a - sn * b, g.cy + sn * a + c * b);
  };
  int hits = 0, checked = 0;
  // Camera rays: from the camera side toward the crater, its rim and the dome around it, at up to ~35°.
  for (int i = 0; i < 600; ++i) {
    const Vec2 xy = craterPoint(i % 3 == 0 ? 2.5 : 1.1);
    const Vec3 target = toWorld(Vec3(xy.x(), xy.y(), w.height(xy.x(), xy.y()) + 0.5 * u(rng)));
    const Vec3 o = toWorld(Vec3(80 * u(rng), 80 * u(rng), -120));
    const Vec3 d = (target - o).normalized();
    hits += intersectAgreesWithBruteForce(w, o, d, 1e-9, 1e9, 400.0, fmt::format("camera ray {}", i));
    if (::testing::Test::HasFailure()) return;
    ++checked;
  }
  // Shadow rays: from points on the crater floor and wall (and the dome around it) toward the camera side,
  // as the ring-light visibility casts them; some graze the rim and are blocked by the crater wall.
  int blocked = 0;
  for (int i = 0; i < 600; ++i) {
    const Vec2 xy = craterPoint(i % 4 == 0 ? 1.6 : 1.0);
    double zx, zy;
    const double z = w.height(xy.x(), xy.y(), &zx, &zy);
    const Vec3 n_up = Vec3(zx, zy, -1.0).normalized();  // outward (toward the camera) local normal
    Vec3 dl = Vec3(u(rng), u(rng), -0.2 - std::abs(u(rng))).normalized();
    if (dl.dot(n_up) <= 0.02) dl = (dl + n_up).normalized();
    const Vec3 o = toWorld(Vec3(xy.x(), xy.y(), z));
    const Vec3 d = r * dl;
    blocked += intersectAgreesWithBruteForce(w, o, d, 1e-6, 300.0, 300.0, fmt::format("shadow ray {}", i));
    if (::testing::Test::HasFailure()) return;
    ++checked;
  }
  EXPECT_EQ(checked, 1200);
  EXPECT_GT(hits, 400);   // most camera rays land on the surface
  EXPECT_GT(blocked, 5);  // the rim self-shadows some of the crater
}

// surfaceAt projects a point near the surface along local z onto the patch it was asked for: a hit moved
// along z comes back to itself with intersect()'s normal, and a point over another patch (across the crater's
// rim, beyond the cut) or on the cut wall is refused, so the renderer traces that pixel instead.
TEST_F(WoundShapeTest, SurfaceAtReturnsTheHitOnItsPatchAndRefusesAcrossCreases) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  int on[3] = {0, 0, 0}, refused_across = 0;
  for (int i = 0; i < 2000; ++i) {
    // Camera rays toward the crater and the dome around it.
    const Vec3 target = origin + r * Vec3(6 + 20 * u(rng), -4 + 15 * u(rng), 0);
    const Vec3 o(40 * u(rng), 40 * u(rng), 0);
    const Vec3 d = (target - o).normalized();
    Hit h;
    if (!w.intersect(o, d, 1e-9, 1e9, &h)) continue;
    ASSERT_LE(h.patch, WoundSurfaceShape::kWall);
    ++on[h.patch];
    Hit p;
    const Vec3 off = h.p + r.col(2) * (1e-4 * u(rng));  // off the surface along local z
    if (h.patch == WoundSurfaceShape::kWall) {
      EXPECT_FALSE(w.surfaceAt(off, d, h.patch, &p));
      continue;
    }
    ASSERT_TRUE(w.surfaceAt(off, d, h.patch, &p)) << i;
    EXPECT_LT((p.p - h.p).norm(), 1e-9) << i;
    EXPECT_GT(p.n.dot(h.n), 1.0 - 1e-12) << i;
    EXPECT_LT((p.uv - h.uv).norm(), 1e-9) << i;
    EXPECT_EQ(p.back, h.back);
    EXPECT_EQ(p.on_hull, h.on_hull);
    EXPECT_EQ(p.patch, h.patch);
    // The same point asked for as the other patch lies across the rim.
    const uint8_t other =
        h.patch == WoundSurfaceShape::kDome ? WoundSurfaceShape::kCrater : WoundSurfaceShape::kDome;
    EXPECT_FALSE(w.surfaceAt(off, d, other, &p)) << i;
    ++refused_across;
  }
  EXPECT_GT(on[WoundSurfaceShape::kDome], 500);
  EXPECT_GT(on[WoundSurfaceShape::kCrater], 200);
  EXPECT_GT(refused_across, 800);
  // Beyond the cut (outside the domain ellipse) nothing is returned.
  Hit p;
  const Vec3 beyond = origin + r * Vec3(g.ax * g.rho_max * 1.01, 0, 10);
  EXPECT_FALSE(w.surfaceAt(beyond, Vec3::UnitZ(), WoundSurfaceShape::kDome, &p));
}

}  // namespace
}  // namespace mvhsi::sim
