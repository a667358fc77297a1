// SPDX-License-Identifier: Apache-2.0
// Surface shading shared by the DSLR and CCD renderers: the colour, texture and tissue state of a traced
// sample and the exact ring-light irradiance at it.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "sim/lighting.h"
#include "sim/rig.h"
#include "sim/scene.h"
#include "sim/spectral_model.h"
#include "sim/tracer.h"

namespace mvhsi::sim {

// A tissue material's skin textures as the DSLR shading samples them: its deep texture blurred by
// sub-surface scattering per colour channel (three DFT blurs, ~0.1 s of a wound shot's set-up) and the
// stack of those with the fine texture. A renderer keeps them across the shots of a series: they depend
// only on the source textures and the blur widths, which are compared on every lookup.
class SkinTextureCache {
 public:
  struct Entry {
    // The sources are held, so no other texture can take their addresses while the entry lives.
    std::shared_ptr<const NoiseTexture> fine, deep;
    std::array<double, 3> sigma_mm{};
    std::array<std::shared_ptr<const NoiseTexture>, 3> deep_rgb;
    std::shared_ptr<const NoiseTextureStack> stack;
  };
  const Entry* find(const NoiseTexture* fine, const NoiseTexture* deep,
                    const std::array<double, 3>& sigma_mm) const;
  const Entry& insert(Entry entry);  // evicts everything once kMaxEntries are held (scenes change rarely)
  static constexpr size_t kMaxEntries = 16;

 private:
  std::vector<Entry> entries_;
};

// Per-shot shading: colour, texture and tissue state of a traced sample.
class ShadingContext {
 public:
  enum Mode { kDslr, kSpectral };
  // `skin_cache` (optional) keeps the skin textures across shots (DslrRenderer).
  ShadingContext(const Rig& rig, const Scene& scene, double time_s, Mode mode,
                 SkinTextureCache* skin_cache = nullptr);

  // Exact lighting at a sample (ring light, mirror images, shadows; specular when the material has it and
  // realism.specular is on).
  Irradiance light(const Sample& s, PathSet* paths = nullptr) const;
  // The same in two parts (LightModel::pathWeights / fromWeights): per-path weights at the sample's
  // position, and the irradiance they give with the sample's own normal (false: evaluate exactly).
  void lightWeights(const Sample& s, float* w, PathSet* paths) const;
  // A glossy specular material (Blinn–Phong exponent above kMaxInterpolatedGloss, e.g. the phantom's
  // polycarbonate wall at 150): its highlights are a few pixels wide, so LightGrid evaluates it exactly
  // wherever plain interpolation does not apply. Skin (25–30) is not glossy in this sense.
  static constexpr double kMaxInterpolatedGloss = 50.0;
  bool glossy(const Sample& s) const;
  bool lightFromWeights(const Sample& s, const float* w, Irradiance* e) const;
  // DSLR: linear relative radiance (B,G,R), 1 = 100 % white diffuser at the reference point.
  Vec3 radiance(const Sample& s, const Irradiance& e, const Eigen::Matrix2d* jac) const;
  Vec3 albedoRgb(const Sample& s, const Eigen::Matrix2d* jac) const;
  double footprintMm(const Sample& s, const Eigen::Matrix2d* jac) const;
  TissueState tissueState(const Sample& s) const;
  double sto2(const Sample& s) const;  // NaN unless tissue
  double time() const { return time_; }
  double referenceIrradiance() const { return e_ref_; }
  const Scene& scene() const { return scene_; }
  const Rig& rig() const { return rig_; }
  double focalPx() const { return focal_px_; }
  void setFocalPx(double f) { focal_px_ = f; }

 private:
  // The sample's material when its specular term is rendered (realism.specular on, f0 > 0), else null.
  const Material* specularMaterial(const Sample& s) const;
  const Rig& rig_;
  const Scene& scene_;
  spectral::ExtinctionTable table_;
  double time_;
  double e_ref_;
  double focal_px_ = 3272.7;
  std::vector<std::unique_ptr<TissueRgbLut>> luts_;                           // per material (tissue only)
  std::vector<std::array<std::shared_ptr<const NoiseTexture>, 3>> deep_rgb_;  // SSS-blurred, per channel
  std::vector<std::shared_ptr<const NoiseTextureStack>> skin_textures_;  // per material: fine, deep B, G, R
  std::vector<Vec3> film_rgb_;                                           // HbFilm colour per material
};

// Diffusion length 1/µeff = 1/√(3µa(µa+µs′)) of a tissue at wavelength nm, mm (scale of the sub-surface
// blur of skin texture).
double diffusionLengthMm(const TissueModel& model, double nm, const TissueState& s);

// Reflectance of an HbFilm material at nm (Beer–Lambert, decadic).
double filmReflectance(const spectral::ExtinctionTable& table, const Material& m, double nm);

}  // namespace mvhsi::sim
