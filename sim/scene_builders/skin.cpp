// SPDX-License-Identifier: Apache-2.0
#include "sim/scene_builders/skin.h"

namespace mvhsi::sim {

std::shared_ptr<NoiseTexture> skinFine(uint64_t seed) {
  return std::make_shared<NoiseTexture>(NoiseTexture::generate(1024, 0.05, {{0.05, 1.0}, {0.15, 0.5}}, seed));
}
std::shared_ptr<NoiseTexture> skinDeep(uint64_t seed) {
  return std::make_shared<NoiseTexture>(NoiseTexture::generate(1024, 0.05, {{0.3, 0.6}, {1.2, 0.8}}, seed));
}

ReflectanceModel reflectanceModel(const ParamSet& p) {
  return p.text("tissue.model") == "monte-carlo" ? ReflectanceModel::MonteCarlo : ReflectanceModel::Diffusion;
}

TissueOptics skinOptics(double melanin, ReflectanceModel model) {
  TissueOptics o;
  o.reflectance = model;
  o.mus_prime_500_per_cm = 46.0;
  o.mus_power = 1.421;
  o.melanin_fraction = melanin;
  o.refractive_index = 1.4;
  return o;
}

}  // namespace mvhsi::sim
