// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the sim tests.
#pragma once

#include <gtest/gtest.h>

#include <map>
#include <memory>
#include <string>

#include "sim/rig.h"
#include "sim/scene_library.h"

namespace mvhsi::sim::testing {

// Rig configuration of the shipped defaults (rig.yaml via a scene), with overrides.
inline RigConfig rigConfig(const std::map<std::string, std::string>& overrides = {},
                           const std::string& scene = "checkerboard_flat") {
  auto params = SceneLibrary::builtin().parameters(scene);
  EXPECT_TRUE(params.ok()) << params.status();
  ParamSet p = *params;
  const Status st = p.setAll(overrides, "test");
  EXPECT_TRUE(st.ok()) << st;
  auto cfg = rigConfigFromParams(p);
  EXPECT_TRUE(cfg.ok()) << cfg.status();
  return *cfg;
}

// A spectrally flat, matte material of the given albedo.
inline Material flatMaterial(double albedo) {
  Material m;
  m.albedo = albedo;
  return m;
}

// Every realism effect off individually (so one can be turned back on, unlike realism.clean).
inline std::map<std::string, std::string> clean(std::map<std::string, std::string> extra = {}) {
  std::map<std::string, std::string> o = {
      {"dslr.defocus", "false"},     {"dslr.diffraction", "false"},    {"dslr.lens_blur_px", "0"},
      {"dslr.noise", "false"},       {"dslr.vignetting", "false"},     {"realism.specular", "false"},
      {"realism.sss_blur", "false"}, {"realism.paper_grain", "false"}, {"realism.skin_texture", "false"},
      {"ccd.defocus", "false"},      {"ccd.diffraction", "false"},     {"ccd.lens_blur_px", "0"},
      {"ccd.noise", "false"},        {"ccd.vignetting", "false"}};
  for (const auto& [k, v] : extra) o[k] = v;
  return o;
}

}  // namespace mvhsi::sim::testing
