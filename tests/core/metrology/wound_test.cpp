// SPDX-License-Identifier: Apache-2.0
#include "core/metrology/wound.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mvhsi::metrology {
namespace {

// The sim's wound geometry on a heel-like dome seen by the camera: skin z = 170 + (x² + y²)/(2·60) (bulging
// towards the camera), crater depth·(1 − ρ⁴) with semi-axes 9 × 6 mm turned by 20°, centred at (2, −1).
struct WoundScene {
  double a = 9, b = 6, depth = 3, n = 4, angle = 20 * M_PI / 180, cx = 2, cy = -1;
  double skin(double x, double y) const { return 170 + (x * x + y * y) / 120.0; }
  double rho2(double x, double y) const {
    const double u = std::cos(angle) * (x - cx) + std::sin(angle) * (y - cy);
    const double v = -std::sin(angle) * (x - cx) + std::cos(angle) * (y - cy);
    return (u / a) * (u / a) + (v / b) * (v / b);
  }
  double z(double x, double y) const {
    const double r2 = rho2(x, y);
    return skin(x, y) + (r2 < 1 ? depth * (1 - std::pow(r2, n / 2)) : 0.0);
  }
  std::vector<cv::Point3d> rim(int k = 72) const {
    std::vector<cv::Point3d> r;
    for (int i = 0; i < k; ++i) {
      const double ph = 2 * M_PI * i / k, u = a * std::cos(ph), v = b * std::sin(ph);
      const double x = cx + std::cos(angle) * u - std::sin(angle) * v,
                   y = cy + std::sin(angle) * u + std::cos(angle) * v;
      r.emplace_back(x, y, skin(x, y));
    }
    return r;
  }
  double volume() const { return M_PI * a * b * depth * n / (n + 2); }
};

recon::TriangleMesh heightFieldMesh(const WoundScene& w, double spacing, double half) {
  recon::TriangleMesh m;
  const int N = static_cast<int>(2 * half / spacing) + 1;
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i) {
      const double x = -half + i * spacing, y = -half + j * spacing;
      m.vertices.emplace_back(float(x), float(y), float(w.z(x, y)));
    }
  for (int j = 0; j + 1 < N; ++j)
    for (int i = 0; i + 1 < N; ++i) {
      const int a = j * N + i;
      m.faces.emplace_back(a, a + N, a + 1);
      m.faces.emplace_back(a + 1, a + N, a + N + 1);
    }
  return m;
}

double polygonArea2d(const std::vector<cv::Point3d>& r) {
  double s = 0;
  for (size_t i = 0; i < r.size(); ++i)
    s += r[i].x * r[(i + 1) % r.size()].y - r[(i + 1) % r.size()].x * r[i].y;
  return 0.5 * std::abs(s);
}

TEST(WoundTest, GivenRimGivesAreaDepthAndVolume) {
  const WoundScene w;
  const recon::TriangleMesh mesh = heightFieldMesh(w, 0.1, 20);
  const auto rim = w.rim();
  auto m = measureWound(mesh, rim);
  ASSERT_TRUE(m.ok()) << m.status();
  // The mesh covers the rim: the projected area is the rim polygon's own area (exact clipping), which is
  // the 72-gon inscribed in the 9 × 6 ellipse, 0.13 % below π·a·b, seen in a plane tilted ~2° (+0.07 %).
  EXPECT_NEAR(m->coverage, 1.0, 1e-9);
  EXPECT_NEAR(m->projected_area_mm2, polygonArea2d(rim), 0.002 * polygonArea2d(rim));
  EXPECT_NEAR(m->projected_area_mm2, M_PI * w.a * w.b, 0.003 * M_PI * w.a * w.b);
  // The lid is the skin (quadratic, fitted to the rim and the skin around it) to the tilt of the rim plane;
  // the mesh interpolates
  // the crater linearly over 0.1 mm: volume within 0.5 %, depth within 0.01 mm (3 mm · (1 − cos 2°) + mesh).
  EXPECT_LT(m->lid_rms_mm, 0.002);
  EXPECT_NEAR(m->volume_mm3, w.volume(), 0.005 * w.volume());
  EXPECT_NEAR(m->max_depth_mm, w.depth, 0.01);
  EXPECT_NEAR(m->mean_depth_mm, m->volume_mm3 / m->projected_area_mm2, 1e-9);
  double perimeter = 0;
  for (size_t i = 0; i < rim.size(); ++i) perimeter += cv::norm(rim[(i + 1) % rim.size()] - rim[i]);
  EXPECT_NEAR(m->perimeter_mm, perimeter, 1e-9);
  // Surface areas by midpoint quadrature of the truth over the ellipse.
  double bed = 0, skin = 0;
  const double h = 0.02;
  for (double x = -10; x < 12; x += h)
    for (double y = -10; y < 10; y += h) {
      const double xm = x + h / 2, ym = y + h / 2;
      if (w.rho2(xm, ym) >= 1) continue;
      const double e = 1e-5;
      const double zx = (w.z(xm + e, ym) - w.z(xm - e, ym)) / (2 * e),
                   zy = (w.z(xm, ym + e) - w.z(xm, ym - e)) / (2 * e);
      const double sx = xm / 60, sy = ym / 60;
      bed += std::sqrt(1 + zx * zx + zy * zy) * h * h;
      skin += std::sqrt(1 + sx * sx + sy * sy) * h * h;
    }
  EXPECT_NEAR(m->surface_area_mm2, bed, 0.01 * bed);
  EXPECT_NEAR(m->lid_area_mm2, skin, 0.005 * skin);
  EXPECT_GT(m->surface_area_mm2, m->lid_area_mm2);  // the crater's walls add area
}

TEST(WoundTest, HolesInsideTheRimAreInterpolated) {
  // The steep wall next to the rim lost (as the window matcher loses it): faces with any vertex in the band
  // 0.9 < ρ < 1 removed. The covered part's volume misses the band; the total interpolates it from the bed
  // inside and zero at the rim. The band's true volume: π·a·b·depth·∫ over ρ∈[0.9,1] of (1−ρ⁴)·2ρ dρ
  // = 5.6 mm³ of 339 (1.7 %); harmonic (near-linear across the 0.6–0.9 mm band) interpolation of the
  // concave profile errs by ≈ 10 % of that: total within 0.5 %.
  const WoundScene w;
  recon::TriangleMesh mesh = heightFieldMesh(w, 0.1, 20);
  std::vector<cv::Vec3i> kept;
  for (const auto& f : mesh.faces) {
    bool in_band = false;
    for (int k = 0; k < 3; ++k) {
      const auto& v = mesh.vertices[static_cast<size_t>(f[k])];
      const double r2 = w.rho2(v[0], v[1]);
      in_band |= r2 > 0.81 && r2 < 1.0;
    }
    if (!in_band) kept.push_back(f);
  }
  mesh.faces = kept;
  auto m = measureWound(mesh, w.rim());
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_LT(m->coverage, 0.85);
  EXPECT_NEAR(m->hole_area_mm2, m->rim_polygon_area_mm2 - m->projected_area_mm2, 1e-9);
  EXPECT_LT(m->volume_mm3, 0.99 * w.volume());
  EXPECT_NEAR(m->total_volume_mm3, m->volume_mm3 + m->hole_volume_mm3, 1e-9);
  EXPECT_NEAR(m->total_volume_mm3, w.volume(), 0.005 * w.volume());
}

// The reconstruction flags interpolated (filled) points; the measurement says how much of its area and volume
// rests on them: here every vertex of the crater's outer half (ρ > 0.7) is filled.
TEST(WoundTest, FilledAreaAndVolumeAreReported) {
  const WoundScene w;
  recon::TriangleMesh mesh = heightFieldMesh(w, 0.1, 20);
  std::vector<float> filled;
  for (const auto& v : mesh.vertices) filled.push_back(w.rho2(v[0], v[1]) > 0.49 && w.rho2(v[0], v[1]) < 1.0);
  mesh.properties.push_back({"filled", filled});
  auto m = measureWound(mesh, w.rim());
  ASSERT_TRUE(m.ok()) << m.status();
  // The ring 0.7 < ρ < 1 is 51 % of the ellipse; triangles straddling its edges count by their share of
  // filled vertices (±0.5 % of the area at 0.1 mm spacing over a ≈ 48 mm + 34 mm boundary).
  EXPECT_NEAR(m->filled_area_mm2, 0.51 * m->projected_area_mm2, 0.01 * m->projected_area_mm2);
  // Its volume: π·a·b·depth·∫ over ρ∈[0.7,1] of (1−ρ⁴)·2ρ dρ = π·a·b·depth·(0.51 − (1 − 0.7⁶)/3).
  const double ring = M_PI * w.a * w.b * w.depth * (0.51 - (1 - std::pow(0.7, 6)) / 3);
  EXPECT_NEAR(m->filled_volume_mm3, ring, 0.02 * ring);
  EXPECT_FALSE(m->deepest_point_filled);  // the bottom (ρ = 0) is matched
  // Without the property nothing counts as filled.
  mesh.properties.clear();
  auto plain = measureWound(mesh, w.rim());
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->filled_area_mm2, 0.0);
}

TEST(WoundTest, PlaneLidOverACurvedHeelUnderestimatesTheVolume) {
  // Why the lid is curved: over a 60 mm-radius heel a flat lid through the rim lies below the bulging skin
  // in the middle (sagitta 6²/120 … 9²/120 = 0.3 … 0.7 mm), losing ~10 % of the volume.
  const WoundScene w;
  const recon::TriangleMesh mesh = heightFieldMesh(w, 0.1, 20);
  WoundOptions o;
  o.lid = LidModel::kPlane;
  auto flat = measureWound(mesh, w.rim(), o);
  ASSERT_TRUE(flat.ok());
  EXPECT_LT(flat->volume_mm3, 0.95 * w.volume());
}

TEST(WoundTest, AutomaticRimFindsTheCrater) {
  const WoundScene w;
  const recon::TriangleMesh mesh = heightFieldMesh(w, 0.1, 20);
  auto rim = detectWoundRim(mesh);
  ASSERT_TRUE(rim.ok()) << rim.status();
  auto m = measureWound(mesh, *rim);
  ASSERT_TRUE(m.ok()) << m.status();
  // The outline lies where the crater is 0.1 mm deep (ρ = (1 − 0.1/3)^¼ = 0.9916, i.e. ~0.06 mm inside the
  // rim) pushed out by one 0.1 mm raster cell: within (0.08 + 0.1) mm of the true rim, i.e. ±5 % of the area
  // of a 7.3 mm mean-radius ellipse; the volume hardly depends on the outer edge (< 2 %).
  EXPECT_NEAR(m->projected_area_mm2, M_PI * w.a * w.b, 0.05 * M_PI * w.a * w.b);
  EXPECT_NEAR(m->volume_mm3, w.volume(), 0.02 * w.volume());
  EXPECT_NEAR(m->max_depth_mm, w.depth, 0.02);
}

TEST(WoundTest, BadInputs) {
  const WoundScene w;
  const recon::TriangleMesh mesh = heightFieldMesh(w, 0.5, 20);
  EXPECT_EQ(measureWound(mesh, {{0, 0, 170}, {1, 0, 170}}).status().code(),
            absl::StatusCode::kInvalidArgument);
  std::vector<cv::Point3d> far_rim;
  for (const auto& p : w.rim()) far_rim.emplace_back(p.x + 100, p.y, p.z);
  EXPECT_EQ(measureWound(mesh, far_rim).status().code(), absl::StatusCode::kFailedPrecondition);
  recon::TriangleMesh flat = heightFieldMesh(WoundScene{.depth = 0}, 0.5, 20);
  EXPECT_EQ(detectWoundRim(flat).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(rimFromPixels(mesh, {{1, 1}}).status().code(), absl::StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace mvhsi::metrology
