// SPDX-License-Identifier: Apache-2.0
// The rig's configuration from the resolved parameters of sim/scenes/rig.yaml (and a scene's changed
// defaults); `realism.clean` turns every optical and sensor imperfection off at once.
#include <algorithm>

#include "sim/frames.h"
#include "sim/scene_library.h"

namespace mvhsi::sim {

StatusOr<RigConfig> rigConfigFromParams(const ParamSet& p) {
  RigConfig c;
  const bool clean = p.flag("realism.clean");
  DslrConfig& d = c.dslr;
  d.pixel_pitch_mm = p.number("dslr.pixel_pitch_mm");
  CameraModel& cam = d.camera;
  cam.width = p.integer("dslr.width");
  cam.height = p.integer("dslr.height");
  cam.fx = p.number("dslr.focal_mm") / d.pixel_pitch_mm;
  cam.fy = cam.fx * p.number("dslr.aspect");
  cam.cx = 0.5 * (cam.width - 1) + p.number("dslr.cx_offset_px");
  cam.cy = 0.5 * (cam.height - 1) + p.number("dslr.cy_offset_px");
  cam.skew = p.number("dslr.skew");
  cam.dist = {p.number("dslr.k1"), p.number("dslr.k2"), p.number("dslr.p1"), p.number("dslr.p2"),
              p.number("dslr.k3")};
  MVHSI_RETURN_IF_ERROR(cam.validate("dslr (sim)"));
  d.defocus = p.flag("dslr.defocus") && !clean;
  d.lens_blur_px = clean ? 0.0 : p.number("dslr.lens_blur_px");
  d.diffraction = p.flag("dslr.diffraction") && !clean;
  d.noise = p.flag("dslr.noise") && !clean;
  d.full_well_e = p.number("dslr.full_well_e");
  d.read_noise_e = p.number("dslr.read_noise_e");
  d.white_level = p.number("dslr.white_level");
  d.vignetting = p.flag("dslr.vignetting") && !clean;
  d.vignetting_power = p.number("dslr.vignetting_power");
  d.bayer = p.flag("dslr.bayer") && !clean;
  TubeConfig& t = c.tube;
  t.present = p.flag("tube.present");
  t.inner_mm = p.number("tube.inner_mm");
  t.length_mm = p.number("tube.length_mm");
  t.camera_to_tube_mm = p.number("tube.camera_to_tube_mm");
  t.reflectivity = p.number("tube.reflectivity");
  t.offset_x_mm = p.number("tube.offset_x_mm");
  t.offset_y_mm = p.number("tube.offset_y_mm");
  t.tilt_x_mrad = p.number("tube.tilt_x_mrad");
  t.tilt_y_mrad = p.number("tube.tilt_y_mrad");
  t.roll_mrad = p.number("tube.roll_mrad");
  const char* names[4] = {"left", "right", "top", "bottom"};
  for (int m = 0; m < 4; ++m) {
    const std::string k = std::string("mirror.") + names[m];
    t.mirrors[size_t(m)] = {p.number(k + ".twist_mrad"), p.number(k + ".pitch_mrad"),
                            p.number(k + ".offset_mm")};
  }
  c.max_bounces = p.integer("rig.max_bounces");
  c.target_distance_mm = t.camera_to_tube_mm + t.length_mm + p.number("rig.target_gap_mm");
  c.reference_distance_mm = p.number("rig.reference_distance_mm") > 0 ? p.number("rig.reference_distance_mm")
                                                                      : c.target_distance_mm;
  d.focus_distance_mm = p.number("dslr.focus_mm") > 0 ? p.number("dslr.focus_mm") : c.target_distance_mm;
  c.light.radius_mm = p.number("light.radius_mm");
  c.light.width_mm = std::min(p.number("light.width_mm"), 2.0 * c.light.radius_mm);
  c.light.z_mm = t.camera_to_tube_mm + p.number("light.z_offset_mm");
  c.light.emission_power = p.number("light.emission_power");
  c.light.shadows = p.flag("light.shadows");
  c.realism.specular = p.flag("realism.specular") && !clean;
  c.realism.sss_blur = p.flag("realism.sss_blur") && !clean;
  c.realism.paper_grain = p.flag("realism.paper_grain") && !clean;
  c.realism.skin_texture = p.flag("realism.skin_texture") && !clean;
  CcdConfig& cc = c.ccd;
  cc.pixel_pitch_mm = p.number("ccd.pixel_pitch_mm");
  cc.focal_length_mm = p.number("ccd.focal_mm");
  CameraModel& k = cc.camera;
  k.width = p.integer("ccd.width");
  k.height = p.integer("ccd.height");
  k.fx = k.fy = cc.focal_length_mm * (1.0 + p.number("ccd.scale")) / cc.pixel_pitch_mm;
  k.cx = 0.5 * (k.width - 1) + p.number("ccd.cx_offset_px");
  k.cy = 0.5 * (k.height - 1) + p.number("ccd.cy_offset_px");
  k.dist = {p.number("ccd.k1"), p.number("ccd.k2"), 0.0, 0.0, 0.0};
  MVHSI_RETURN_IF_ERROR(k.validate("ccd (sim)"));
  cc.rotation = rotXYZ(1e-3 * p.number("ccd.rot_x_mrad"), 1e-3 * p.number("ccd.rot_y_mrad"),
                       1e-3 * p.number("ccd.rot_z_mrad"));
  cc.centre_mm = Vec3(p.number("ccd.shift_x_mm"), p.number("ccd.shift_y_mm"), p.number("ccd.shift_z_mm"));
  cc.f_number = p.number("ccd.f_number");
  cc.defocus = p.flag("ccd.defocus") && !clean;
  cc.diffraction = p.flag("ccd.diffraction") && !clean;
  cc.focus_distance_mm = c.target_distance_mm - cc.centre_mm.z();
  cc.lens_blur_px = clean ? 0.0 : p.number("ccd.lens_blur_px");
  cc.noise = p.flag("ccd.noise") && !clean;
  cc.full_well_e = p.number("ccd.full_well_e");
  cc.read_noise_e = p.number("ccd.read_noise_e");
  cc.dark_e_per_s = p.number("ccd.dark_e_per_s");
  cc.bias_dn_12bit = p.number("ccd.bias_dn");
  cc.electrons_per_s_per_nm = p.number("ccd.electrons_per_s_per_nm");
  cc.vignetting = p.flag("ccd.vignetting") && !clean;
  cc.vignetting_power = p.number("ccd.vignetting_power");
  if (t.present && c.light.z_mm >= t.camera_to_tube_mm) {
    return absl::InvalidArgumentError(
        "rig: the ring light must sit in front of the tube's near end (light.z_offset_mm < 0)");
  }
  return c;
}

}  // namespace mvhsi::sim
