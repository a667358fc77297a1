// SPDX-License-Identifier: Apache-2.0
// `blood_phantom`: a tube of blood deoxygenated step by step with dithionite, one shot per recipe, with the
// chemistry's StO2 and pO2 as truth.
#include <algorithm>
#include <cmath>

#include "sim/scene_builders/skin.h"

namespace mvhsi::sim {

Status buildPhantom(BuildContext& b) {
  const ParamSet& p = b.p;
  MVHSI_ASSIGN_OR_RETURN(const std::vector<double> doses,
                         parseList(p.text("doses_ml"), b.out->name + ": doses_ml"));
  PhantomChemistry chem;
  chem.volume_ml = p.number("volume_ml");
  chem.thb_uM = p.number("thb_uM");
  chem.efficiency = p.number("efficiency");
  chem.temperature_c = p.number("temperature_c");
  const auto recipes = phantomRecipes(chem, doses);
  const int which = p.integer("recipe");
  if (which > int(recipes.size())) {
    return absl::OutOfRangeError(
        fmt::format("{}: recipe {} but only {} doses given", b.out->name, which, recipes.size()));
  }
  nlohmann::json table = nlohmann::json::array();
  for (const auto& r : recipes)
    table.push_back({{"recipe", r.index},
                     {"dithionite_ml", r.dithionite_ml},
                     {"po2_mmHg", r.po2_mmHg},
                     {"po2_37c_mmHg", r.po2_37c_mmHg},
                     {"sto2", r.sto2}});
  b.out->truth["recipes"] = table;
  b.out->truth["chemistry"] = {{"volume_ml", chem.volume_ml},
                               {"thb_uM", chem.thb_uM},
                               {"heme_uM", 4 * chem.thb_uM},
                               {"po2_initial_mmHg", chem.po2_initial_mmHg},
                               {"alpha_uM_per_mmHg", chem.alpha_uM_per_mmHg},
                               {"dithionite_mg_per_ml", chem.dithionite_mg_per_ml},
                               {"efficiency", chem.efficiency},
                               {"temperature_c", chem.temperature_c}};
  const double radius = p.number("radius_mm"), len = p.number("length_mm");
  const double ang = p.number("angle_deg") * kDeg, tilt = p.number("tilt_deg") * kDeg;
  const Vec3 axis =
      Vec3(std::cos(ang) * std::cos(tilt), std::sin(ang) * std::cos(tilt), std::sin(tilt)).normalized();
  // The tube's top line passes through (0, 0, target): axis one radius further away.
  const Vec3 up = (Vec3(0, 0, -1) - Vec3(0, 0, -1).dot(axis) * axis).normalized();
  const Vec3 mid = Vec3(0, 0, b.rc.target_distance_mm) - radius * up;
  const Vec3 a = mid - 0.5 * len * axis, e = mid + 0.5 * len * axis;
  TissueOptics optics;
  optics.reflectance = reflectanceModel(p);
  optics.mus_prime_500_per_cm = p.number("mus_prime_500_per_cm");
  optics.mus_power = p.number("mus_power");
  optics.melanin_fraction = 0.0;
  optics.refractive_index = 1.33;
  optics.bloodless_baseline = false;
  for (const auto& r : recipes) {
    if (which != 0 && r.index != which) continue;
    auto scene = std::make_shared<Scene>();
    Material m;
    m.name = "blood_phantom";
    m.kind = SpectralKind::Tissue;
    m.optics = optics;
    m.nominal = TissueState{r.sto2, chem.thb_uM, 1.0};
    m.specular_f0 = p.number("specular_f0");
    m.specular_exponent = p.number("specular_exponent");
    // Fine albedo mottling, the same multiplicative texture as skin pores (spectrally flat, so the
    // second-derivative oximetry does not see it), carried by the surface so every view sees it in place.
    m.skin_fine_contrast = p.number("surface_texture_contrast");
    if (m.skin_fine_contrast > 0) m.skin_fine = skinFine(uint64_t(p.integer("seed")) + 31);
    const int mi = scene->addMaterial(m);
    const int obj = scene->addObject("phantom_tube", std::make_unique<CapsuleShape>(a, e, up, radius), mi);
    // Table under the tube (black cloth), just below its lowest point.
    double zlow = std::max(a.z(), e.z()) + radius + 0.5;
    addBackground(scene.get(), zlow, 2000, 0.03, "black_cloth");
    nlohmann::json t;
    t["type"] = "blood_phantom";
    t["object_id"] = obj + 1;
    t["recipe"] = r.index;
    t["sto2"] = r.sto2;
    t["po2_mmHg"] = r.po2_mmHg;
    t["po2_37c_mmHg"] = r.po2_37c_mmHg;
    t["thb_uM"] = chem.thb_uM;
    t["tube"] = {{"axis_a", vecJson(a)}, {"axis_b", vecJson(e)}, {"radius_mm", radius}};
    b.out->shots.push_back({fmt::format("recipe_{}", r.index), scene, t});
  }
  b.out->spectral = true;
  return OkStatus();
}

}  // namespace mvhsi::sim
