// SPDX-License-Identifier: Apache-2.0
// `fingers`: three fingers on a cloth through an arterial occlusion (baseline, occlusion, reperfusion), their
// StO2 following the protocol's time course.
#include <algorithm>
#include <cmath>

#include "sim/scene_builders/skin.h"

namespace mvhsi::sim {

Status buildFingers(BuildContext& b) {
  const ParamSet& p = b.p;
  OcclusionProtocol pr;
  pr.baseline_s = p.number("baseline_s");
  pr.occlusion_s = p.number("occlusion_s");
  pr.reperfusion_s = p.number("reperfusion_s");
  pr.sto2_baseline = p.number("sto2_baseline");
  pr.sto2_floor = p.number("sto2_floor");
  pr.tau_desat_s = p.number("tau_desat_s");
  pr.tau_up_s = p.number("tau_up_s");
  pr.tau_recovery_s = p.number("tau_recovery_s");
  pr.overshoot = p.number("overshoot");
  pr.thb_baseline_uM = p.number("thb_uM");
  auto course = std::make_shared<OcclusionCourse>(pr);
  MVHSI_ASSIGN_OR_RETURN(b.out->times_s, parseList(p.text("time_s"), b.out->name + ": time_s"));
  b.out->time_varying = true;
  b.out->course = course;
  const double zt = b.rc.target_distance_mm;
  auto scene = std::make_shared<Scene>();
  const uint64_t seed = uint64_t(p.integer("seed"));
  auto variation = std::make_shared<NoiseTexture>(NoiseTexture::generate(256, 0.5, {{4.0, 1.0}}, seed + 77));
  const double sd = p.number("spatial_sd");
  // Three fingers (index, middle, ring) lying on the cloth, tips toward −y (up in the image).
  struct Finger {
    double x, radius, tip_y, base_y, offset;
  };
  const Finger fingers[3] = {
      {-17.8, 8.0, -26.0, 60.0, -0.010}, {0.0, 8.6, -34.0, 60.0, 0.004}, {17.6, 8.1, -28.0, 60.0, 0.006}};
  const double z_table = zt + 2 * 8.6 + 0.3;
  int ids[3];
  for (int f = 0; f < 3; ++f) {
    const Finger& fg = fingers[f];
    Material m;
    m.name = fmt::format("finger_{}", f + 1);
    m.kind = SpectralKind::Tissue;
    m.optics = skinOptics(p.number("melanin"), reflectanceModel(p));
    m.nominal = TissueState{pr.sto2_baseline, pr.thb_baseline_uM, 1.0};
    const double offset = fg.offset;
    m.field = [course, variation, sd, offset](const Vec3&, const Vec2& uv, double t) {
      const double dv = sd * variation->sample(uv, 0.5);
      return TissueState{std::clamp(course->sto2(t) + offset + dv, 0.0, 1.0),
                         course->thb(t) * (1.0 + 0.5 * dv), 1.0};
    };
    m.skin_fine = skinFine(seed + 21 + f);
    m.skin_fine_contrast = 0.03;
    m.skin_deep = skinDeep(seed + 31 + f);
    m.skin_deep_contrast = 0.06;
    m.specular_f0 = 0.028;
    m.specular_exponent = 25;
    const int mi = scene->addMaterial(m);
    const double zc = z_table - fg.radius;
    ids[f] =
        scene->addObject(m.name,
                         std::make_unique<CapsuleShape>(Vec3(fg.x, fg.tip_y + fg.radius, zc),
                                                        Vec3(fg.x, fg.base_y, zc), Vec3(0, 0, -1), fg.radius),
                         mi);
  }
  addBackground(scene.get(), z_table, 2000, 0.03, "black_cloth");
  nlohmann::json t;
  t["type"] = "finger_occlusion";
  t["finger_object_ids"] = {ids[0] + 1, ids[1] + 1, ids[2] + 1};
  t["finger_offsets"] = {fingers[0].offset, fingers[1].offset, fingers[2].offset};
  t["protocol"] = {{"baseline_s", pr.baseline_s},
                   {"occlusion_s", pr.occlusion_s},
                   {"reperfusion_s", pr.reperfusion_s},
                   {"cuff_release_s", pr.baseline_s + pr.occlusion_s},
                   {"sto2_baseline", pr.sto2_baseline},
                   {"sto2_floor", pr.sto2_floor},
                   {"tau_desat_s", pr.tau_desat_s},
                   {"tau_up_s", pr.tau_up_s},
                   {"tau_recovery_s", pr.tau_recovery_s},
                   {"overshoot", pr.overshoot},
                   {"sto2_at_release", course->releaseSto2()},
                   {"peak_sto2", course->peakSto2()},
                   {"peak_after_release_s", course->peakTimeAfterReleaseS()}};
  t["roi_definition"] =
      "all finger skin; ROI StO2(t) = course(t) + finger offset + zero-mean spatial variation";
  nlohmann::json curve = nlohmann::json::array();
  const double total = pr.baseline_s + pr.occlusion_s + pr.reperfusion_s;
  for (double ts = 0; ts <= total + 1e-9; ts += 1.0) curve.push_back({ts, course->sto2(ts), course->thb(ts)});
  t["roi_course"] = {{"columns", {"time_s", "sto2", "thb_uM"}}, {"samples", curve}};
  b.out->truth = t;
  b.out->shots.push_back({"shot", scene, t});
  b.out->spectral = true;
  return OkStatus();
}

}  // namespace mvhsi::sim
