// SPDX-License-Identifier: Apache-2.0
#include "sim/shading.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/checker_coverage.h"
#include "sim/parallel.h"

namespace mvhsi::sim {

double diffusionLengthMm(const TissueModel& model, double nm, const TissueState& s) {
  const double mua = model.mua(nm, s), musp = model.musp(nm, s);
  return 10.0 / std::sqrt(3.0 * mua * (mua + musp));
}

double filmReflectance(const spectral::ExtinctionTable& table, const Material& m, double nm) {
  const double s = m.nominal.sto2;
  const double eps = s * table.hbo2(nm) + (1.0 - s) * table.hb(nm);
  return m.albedo * std::pow(10.0, -eps * m.film_cl_mol_cm);
}

const SkinTextureCache::Entry* SkinTextureCache::find(const NoiseTexture* fine, const NoiseTexture* deep,
                                                      const std::array<double, 3>& sigma_mm) const {
  for (const Entry& e : entries_)
    if (e.fine.get() == fine && e.deep.get() == deep && e.sigma_mm == sigma_mm) return &e;
  return nullptr;
}

const SkinTextureCache::Entry& SkinTextureCache::insert(Entry entry) {
  if (entries_.size() >= kMaxEntries) entries_.clear();
  entries_.push_back(std::move(entry));
  return entries_.back();
}

ShadingContext::ShadingContext(const Rig& rig, const Scene& scene, double time_s, Mode mode,
                               SkinTextureCache* skin_cache)
    : rig_(rig), scene_(scene), table_(spectral::ExtinctionTable::prahl()), time_(time_s) {
  e_ref_ = rig.referenceIrradiance();
  focal_px_ = rig.config().dslr.camera.fx;
  const auto& mats = scene.materials();
  luts_.resize(mats.size());
  deep_rgb_.resize(mats.size());
  skin_textures_.resize(mats.size());
  film_rgb_.assign(mats.size(), Vec3::Zero());
  if (mode != kDslr) return;
  SkinTextureCache this_shot;  // without the caller's cache, for this shot only
  SkinTextureCache& cache = skin_cache ? *skin_cache : this_shot;
  static const double kChannelNm[3] = {462.0, 535.0, 602.0};
  for (size_t i = 0; i < mats.size(); ++i) {
    const Material& m = mats[i];
    if (m.kind == SpectralKind::HbFilm) {
      Vec3 num = Vec3::Zero(), den = Vec3::Zero();
      for (double nm = 400.0; nm <= 700.0; nm += 1.0) {
        const double r = filmReflectance(table_, m, nm), e = halogenRelative(nm);
        for (int ch = 0; ch < 3; ++ch) {
          num[ch] += e * dslrChannelSensitivity(ch, nm) * r;
          den[ch] += e * dslrChannelSensitivity(ch, nm);
        }
      }
      film_rgb_[i] = num.cwiseQuotient(den);
    }
    if (m.kind != SpectralKind::Tissue) continue;
    const TissueModel model(table_, m.optics);
    luts_[i] = std::make_unique<TissueRgbLut>(model, std::max(200.0, 2.0 * m.nominal.thb_uM));
    std::array<double, 3> sigma_mm{};
    for (int ch = 0; ch < 3; ++ch)
      sigma_mm[size_t(ch)] =
          rig.config().realism.sss_blur ? diffusionLengthMm(model, kChannelNm[ch], m.nominal) : 0.0;
    const SkinTextureCache::Entry* cached = cache.find(m.skin_fine.get(), m.skin_deep.get(), sigma_mm);
    if (!cached) {
      SkinTextureCache::Entry e{m.skin_fine, m.skin_deep, sigma_mm, {}, nullptr};
      if (m.skin_deep) {
        // The three DFT blurs are the largest part of a tissue shot's set-up: one channel per worker
        // (each writes only its own slot, so the result does not depend on the thread count).
        parallelItems(3, [&](int ch, int) {
          e.deep_rgb[size_t(ch)] = std::make_shared<NoiseTexture>(m.skin_deep->blurred(sigma_mm[size_t(ch)]));
        });
      }
      e.stack =
          std::make_shared<NoiseTextureStack>(std::array<const NoiseTexture*, NoiseTextureStack::kChannels>{
              m.skin_fine.get(), e.deep_rgb[0].get(), e.deep_rgb[1].get(), e.deep_rgb[2].get()});
      cached = &cache.insert(std::move(e));
    }
    deep_rgb_[i] = cached->deep_rgb;
    skin_textures_[i] = cached->stack;
  }
}

const Material* ShadingContext::specularMaterial(const Sample& s) const {
  const Material& m = scene_.materialOf(s.object);
  return rig_.config().realism.specular && m.specular_f0 > 0 ? &m : nullptr;
}

Irradiance ShadingContext::light(const Sample& s, PathSet* paths) const {
  return rig_.light().evaluate(s.hit.p, s.hit.n, -s.dir, &scene_, specularMaterial(s), paths,
                               s.hit.on_hull ? s.object : -1);
}

bool ShadingContext::glossy(const Sample& s) const {
  const Material* m = specularMaterial(s);
  return m && m->specular_exponent > kMaxInterpolatedGloss;
}

void ShadingContext::lightWeights(const Sample& s, float* w, PathSet* paths) const {
  rig_.light().pathWeights(s.hit.p, s.hit.n, &scene_, w, paths, s.hit.on_hull ? s.object : -1);
}

bool ShadingContext::lightFromWeights(const Sample& s, const float* w, Irradiance* e) const {
  return rig_.light().fromWeights(s.hit.p, s.hit.n, -s.dir, w, specularMaterial(s), e);
}

double ShadingContext::footprintMm(const Sample& s, const Eigen::Matrix2d* jac) const {
  if (jac) return std::sqrt(std::abs(jac->determinant()));
  return s.unfolded_z / focal_px_ / std::max(0.3, std::abs(s.hit.n.dot(s.dir)));
}

TissueState ShadingContext::tissueState(const Sample& s) const {
  const Material& m = scene_.materialOf(s.object);
  return m.field ? m.field(s.hit.p, s.hit.uv, time_) : m.nominal;
}

double ShadingContext::sto2(const Sample& s) const {
  if (!s.valid()) return std::numeric_limits<double>::quiet_NaN();
  const Material& m = scene_.materialOf(s.object);
  if (m.kind == SpectralKind::HbFilm) return m.nominal.sto2;
  if (m.kind != SpectralKind::Tissue) return std::numeric_limits<double>::quiet_NaN();
  return tissueState(s).sto2;
}

Vec3 ShadingContext::albedoRgb(const Sample& s, const Eigen::Matrix2d* jac) const {
  const Material& m = scene_.materials()[size_t(scene_.objects()[size_t(s.object)].material)];
  const RealismConfig& r = rig_.config().realism;
  const double fp = footprintMm(s, jac);
  switch (m.kind) {
    case SpectralKind::Flat: {
      double a = m.checker.enabled()
                     ? (jac ? checkerCoverage(m.checker, s.hit.uv, *jac) : m.checker.at(s.hit.uv))
                     : m.albedo;
      if (r.paper_grain) a *= m.grainFactor(s.hit.uv, fp);
      return Vec3::Constant(a);
    }
    case SpectralKind::Spectralon:
      return Vec3::Constant(0.99);
    case SpectralKind::HbFilm:
      return film_rgb_[size_t(scene_.objects()[size_t(s.object)].material)];
    case SpectralKind::Tissue: {
      const size_t mi = size_t(scene_.objects()[size_t(s.object)].material);
      const TissueState st = tissueState(s);
      Vec3 rgb = (*luts_[mi])(st.sto2, st.thb_uM);
      if (r.skin_texture) {
        const NoiseTextureStack& stack = *skin_textures_[mi];
        float tex[NoiseTextureStack::kChannels] = {0, 0, 0, 0};
        if (stack.ok()) stack.sample(s.hit.uv, fp, tex);
        auto texture = [&](const NoiseTexture* t, int k) {
          return stack.ok() ? tex[k] : t->sample(s.hit.uv, fp);  // the stack only when the sizes agree
        };
        double fine = 1.0;
        if (m.skin_fine) fine += m.skin_fine_contrast * texture(m.skin_fine.get(), 0);
        for (int ch = 0; ch < 3; ++ch) {
          double deep = 1.0;
          if (deep_rgb_[mi][size_t(ch)])
            deep += m.skin_deep_contrast * texture(deep_rgb_[mi][size_t(ch)].get(), 1 + ch);
          rgb[ch] *= fine * deep;
        }
      }
      return rgb;
    }
  }
  return Vec3::Zero();
}

Vec3 ShadingContext::radiance(const Sample& s, const Irradiance& e, const Eigen::Matrix2d* jac) const {
  const Vec3 a = albedoRgb(s, jac);
  const double spec = rig_.config().realism.specular ? e.specular : 0.0;
  return (s.path_factor / (e_ref_ / M_PI)) * (a * (e.diffuse / M_PI) + Vec3::Constant(spec));
}

}  // namespace mvhsi::sim
