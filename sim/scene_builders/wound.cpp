// SPDX-License-Identifier: Apache-2.0
// `wound`: a foot model (an ellipsoidal dome) with a crater-shaped wound, its skin and wound-bed tissue, and
// the wound's areas, depth and volume by construction and by quadrature.
#include <algorithm>
#include <cmath>

#include "sim/scene_builders/skin.h"

namespace mvhsi::sim {

Status buildWound(BuildContext& b) {
  const ParamSet& p = b.p;
  WoundGeometry g;
  g.ax = p.number("dome_ax_mm");
  g.ay = p.number("dome_ay_mm");
  g.az = p.number("dome_az_mm");
  g.rho_max = p.number("dome_rho_max");
  g.cx = p.number("wound_x_mm");
  g.cy = p.number("wound_y_mm");
  g.wa = p.number("wound_a_mm");
  g.wb = p.number("wound_b_mm");
  g.angle_rad = p.number("wound_angle_deg") * kDeg;
  g.depth = p.number("wound_depth_mm");
  g.exponent = p.number("wound_exponent");
  const Mat3 r = rotXYZ(p.number("tilt_x_deg") * kDeg, p.number("tilt_y_deg") * kDeg, 0.0);
  const Vec3 origin(0, 0, b.rc.target_distance_mm + p.number("apex_offset_z_mm"));
  auto shape = std::make_unique<WoundSurfaceShape>(r, origin, g);
  const WoundSurfaceShape* ws = shape.get();
  // The crater must lie inside the dome's domain.
  for (double ph = 0; ph < 2 * M_PI; ph += M_PI / 90) {
    const double c = std::cos(g.angle_rad), sn = std::sin(g.angle_rad);
    const double u = g.wa * std::cos(ph), v = g.wb * std::sin(ph);
    const double x = g.cx + c * u - sn * v, y = g.cy + sn * u + c * v;
    if ((x / g.ax) * (x / g.ax) + (y / g.ay) * (y / g.ay) > 0.8 * g.rho_max * g.rho_max) {
      return absl::InvalidArgumentError(
          fmt::format("{}: the wound does not fit on the dome; make it smaller", b.out->name));
    }
  }
  auto scene = std::make_shared<Scene>();
  Material m;
  m.name = "skin";
  m.kind = SpectralKind::Tissue;
  m.optics = skinOptics(p.number("skin_melanin"), reflectanceModel(p));
  const TissueState skin{p.number("skin_sto2"), p.number("skin_thb_uM"), 1.0};
  const TissueState bed{p.number("wound_sto2"), p.number("wound_thb_uM"), p.number("wound_scatter")};
  m.nominal = skin;
  const double ca = std::cos(g.angle_rad), sa = std::sin(g.angle_rad);
  m.field = [skin, bed, g, ca, sa](const Vec3&, const Vec2& uv, double) {
    const double u = ca * (uv.x() - g.cx) + sa * (uv.y() - g.cy);
    const double v = -sa * (uv.x() - g.cx) + ca * (uv.y() - g.cy);
    const double rho2 = (u / g.wa) * (u / g.wa) + (v / g.wb) * (v / g.wb);
    if (rho2 >= 1.05 * 1.05) return skin;  // beyond the rim zone (most of the dome): no square root
    const double rho = std::sqrt(rho2);
    // Smooth transition over the rim (ρ 0.92…1.05): wound edge tissue.
    const double w = std::clamp((1.05 - rho) / 0.13, 0.0, 1.0);
    const double sm = w * w * (3 - 2 * w);
    return TissueState{skin.sto2 + sm * (bed.sto2 - skin.sto2), skin.thb_uM + sm * (bed.thb_uM - skin.thb_uM),
                       skin.scatter + sm * (bed.scatter - skin.scatter)};
  };
  const uint64_t seed = uint64_t(p.integer("seed"));
  m.skin_fine = skinFine(seed + 11);
  m.skin_fine_contrast = 0.03;
  m.skin_deep = skinDeep(seed + 12);
  m.skin_deep_contrast = 0.08;
  m.specular_f0 = 0.028;  // n = 1.4
  m.specular_exponent = 30;
  const int mi = scene->addMaterial(m);
  const int obj = scene->addObject("foot_model", std::move(shape), mi);
  addBackground(scene.get(), origin.z() + g.az * (1 - std::sqrt(1 - g.rho_max * g.rho_max)) + 3.0, 2000, 0.85,
                "gypsum_base");
  // Truth: areas, depth, volume by construction and by quadrature.
  const double n = g.exponent;
  nlohmann::json t;
  t["type"] = "wound";
  t["object_id"] = obj + 1;
  t["frame"] = {{"R", matJson(r)},
                {"origin", vecJson(origin)},
                {"meaning", "X_cam = R.(x, y, z) + origin; local z points into the foot (depth direction)"}};
  t["area_projected_mm2"] = M_PI * g.wa * g.wb;
  t["max_depth_mm"] = g.depth;
  t["volume_mm3"] = M_PI * g.wa * g.wb * g.depth * n / (n + 2);
  t["depth_profile"] = fmt::format("depth*(1 - rho^{}) below the intact dome along local z", n);
  // Surface areas by midpoint quadrature on a 600×600 grid over the crater's bounding box.
  double a_dome = 0, a_bed = 0, vol = 0;
  const int kq = 600;
  const double ext = std::max(g.wa, g.wb);
  const double h = 2 * ext / kq;
  for (int j = 0; j < kq; ++j)
    for (int i = 0; i < kq; ++i) {
      const double x = g.cx - ext + (i + 0.5) * h, y = g.cy - ext + (j + 0.5) * h;
      double wx, wy;
      const double w = ws->crater(x, y, &wx, &wy);
      const double u = ca * (x - g.cx) + sa * (y - g.cy), v = -sa * (x - g.cx) + ca * (y - g.cy);
      if ((u / g.wa) * (u / g.wa) + (v / g.wb) * (v / g.wb) >= 1.0) continue;
      double zx, zy;
      ws->dome(x, y, &zx, &zy);
      a_dome += std::sqrt(1 + zx * zx + zy * zy) * h * h;
      a_bed += std::sqrt(1 + (zx + wx) * (zx + wx) + (zy + wy) * (zy + wy)) * h * h;
      vol += w * h * h;
    }
  t["area_surface_mm2"] = a_dome;
  t["wound_bed_area_mm2"] = a_bed;
  t["volume_quadrature_mm3"] = vol;
  nlohmann::json rim = nlohmann::json::array();
  for (int k = 0; k < 72; ++k) {
    const double ph = 2 * M_PI * k / 72;
    const double u = g.wa * std::cos(ph), v = g.wb * std::sin(ph);
    const double x = g.cx + ca * u - sa * v, y = g.cy + sa * u + ca * v;
    rim.push_back(vecJson(origin + r * Vec3(x, y, ws->dome(x, y))));
  }
  t["rim_3d"] = rim;
  const Vec3 deepest = origin + r * Vec3(g.cx, g.cy, ws->height(g.cx, g.cy));
  t["deepest_point"] = vecJson(deepest);
  t["skin"] = {{"sto2", skin.sto2}, {"thb_uM", skin.thb_uM}, {"melanin", p.number("skin_melanin")}};
  t["wound_bed"] = {{"sto2", bed.sto2}, {"thb_uM", bed.thb_uM}, {"scatter", bed.scatter}};
  b.out->truth = t;
  b.out->shots.push_back({"shot", scene, t});
  b.out->spectral = true;
  return OkStatus();
}

}  // namespace mvhsi::sim
