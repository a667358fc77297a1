// SPDX-License-Identifier: Apache-2.0
// Skin for the tissue scenes: its textures and its optics.
#pragma once

#include <memory>

#include "sim/scene_builders/builder.h"

namespace mvhsi::sim {

// Fine (pores, ~0.05–0.15 mm) and deep (~0.3–1.2 mm, blurred by sub-surface scattering) skin texture.
std::shared_ptr<NoiseTexture> skinFine(uint64_t seed);
std::shared_ptr<NoiseTexture> skinDeep(uint64_t seed);
// Rig parameter `tissue.model`: the dermis' reflectance model (both refractive indices used by the builders,
// 1.33 and 1.40, have a stored Monte Carlo table).
ReflectanceModel reflectanceModel(const ParamSet& p);
TissueOptics skinOptics(double melanin, ReflectanceModel model);

}  // namespace mvhsi::sim
