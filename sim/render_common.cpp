// SPDX-License-Identifier: Apache-2.0
#include "sim/render_common.h"

#include "sim/random.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>

namespace mvhsi::sim {

namespace {

struct Pt {
  double x, y;
};
struct Poly {
  Pt v[12];
  int n = 0;
};

// Keeps the part of the polygon where a·p + c ≥ 0 (Sutherland–Hodgman, one edge).
Poly clip(const Poly& in, double ax, double ay, double c) {
  Poly out;
  for (int i = 0; i < in.n; ++i) {
    const Pt& p = in.v[i];
    const Pt& q = in.v[(i + 1) % in.n];
    const double fp = ax * p.x + ay * p.y + c, fq = ax * q.x + ay * q.y + c;
    if (fp >= 0) out.v[out.n++] = p;
    if ((fp >= 0) != (fq >= 0)) {
      const double t = fp / (fp - fq);
      out.v[out.n++] = Pt{p.x + (q.x - p.x) * t, p.y + (q.y - p.y) * t};
    }
  }
  return out;
}

double area(const Poly& p) {
  double a = 0;
  for (int i = 0; i < p.n; ++i) {
    const Pt& u = p.v[i];
    const Pt& w = p.v[(i + 1) % p.n];
    a += u.x * w.y - w.x * u.y;
  }
  return 0.5 * std::abs(a);
}

}  // namespace

double checkerCoverage(const Checker& c, const Vec2& uv_surface, const Eigen::Matrix2d& j) {
  // Work in board coordinates (first inner corner at 0); c.at() takes surface coordinates.
  Checker cb = c;
  cb.origin = Vec2::Zero();
  const Vec2 uv0 = uv_surface - c.origin;
  const double s = c.square_mm;
  const double hu = 0.5 * (std::abs(j(0, 0)) + std::abs(j(0, 1)));
  const double hv = 0.5 * (std::abs(j(1, 0)) + std::abs(j(1, 1)));
  const long ku0 = long(std::ceil((uv0.x() - hu) / s)), ku1 = long(std::floor((uv0.x() + hu) / s));
  const long kv0 = long(std::ceil((uv0.y() - hv) / s)), kv1 = long(std::floor((uv0.y() + hv) / s));
  const long nu = std::max(0L, ku1 - ku0 + 1), nv = std::max(0L, kv1 - kv0 + 1);
  if (nu == 0 && nv == 0) return cb.at(uv0);
  if (nu > 1 || nv > 1) {
    double acc = 0;
    for (int b = 0; b < 8; ++b)
      for (int a = 0; a < 8; ++a) {
        const Vec2 xi((a + 0.5) / 8 - 0.5, (b + 0.5) / 8 - 0.5);
        acc += cb.at(uv0 + j * xi);
      }
    return acc / 64.0;
  }
  Poly square;
  square.n = 4;
  square.v[0] = Pt{-0.5, -0.5};
  square.v[1] = Pt{0.5, -0.5};
  square.v[2] = Pt{0.5, 0.5};
  square.v[3] = Pt{-0.5, 0.5};
  const double U = ku0 * s, V = kv0 * s;
  // u(ξ) − U = J00 ξ + J01 η + (u0 − U), likewise v.
  const int su_list[2] = {-1, 1}, none[1] = {0};
  const int* su_set = nu ? su_list : none;
  const int* sv_set = nv ? su_list : none;
  const int nsu = nu ? 2 : 1, nsv = nv ? 2 : 1;
  double acc = 0;
  for (int a = 0; a < nsu; ++a) {
    const int su = su_set[a];
    for (int b = 0; b < nsv; ++b) {
      const int sv = sv_set[b];
      Poly p = square;
      if (su) p = clip(p, su * j(0, 0), su * j(0, 1), su * (uv0.x() - U));
      if (sv && p.n) p = clip(p, sv * j(1, 0), sv * j(1, 1), sv * (uv0.y() - V));
      if (p.n < 3) continue;
      const Vec2 probe(su ? U + su * 0.5 * s : uv0.x(), sv ? V + sv * 0.5 * s : uv0.y());
      acc += area(p) * cb.at(probe);
    }
  }
  return acc;
}

double diffusionLengthMm(const TissueModel& model, double nm, const TissueState& s) {
  const double mua = model.mua(nm, s), musp = model.musp(nm, s);
  return 10.0 / std::sqrt(3.0 * mua * (mua + musp));
}

double filmReflectance(const spectral::ExtinctionTable& table, const Material& m, double nm) {
  const double s = m.nominal.sto2;
  const double eps = s * table.hbo2(nm) + (1.0 - s) * table.hb(nm);
  return m.albedo * std::pow(10.0, -eps * m.film_cl_mol_cm);
}

// --- ShadingContext ------------------------------------------------------------------------------------

ShadingContext::ShadingContext(const Rig& rig, const Scene& scene, double time_s, Mode mode)
    : rig_(rig), scene_(scene), table_(spectral::ExtinctionTable::prahl()), time_(time_s) {
  e_ref_ = rig.referenceIrradiance();
  focal_px_ = rig.config().dslr.camera.fx;
  const auto& mats = scene.materials();
  luts_.resize(mats.size());
  deep_rgb_.resize(mats.size());
  film_rgb_.assign(mats.size(), Vec3::Zero());
  if (mode != kDslr) return;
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
    if (m.skin_deep) {
      // The three DFT blurs were the largest serial part of a tissue shot's set-up: one channel per worker
      // (each writes only its own slot, so the result does not depend on the thread count).
      parallelItems(3, [&](int ch, int) {
        const double sigma = rig.config().realism.sss_blur ? diffusionLengthMm(model, kChannelNm[ch], m.nominal) : 0.0;
        deep_rgb_[i][size_t(ch)] = std::make_shared<NoiseTexture>(m.skin_deep->blurred(sigma));
      });
    }
  }
}

Irradiance ShadingContext::light(const Sample& s) const {
  const Material& m = scene_.materialOf(s.object);
  const bool spec = rig_.config().realism.specular && m.specular_f0 > 0;
  return rig_.light().evaluate(s.hit.p, s.hit.n, -s.dir, &scene_, spec ? &m : nullptr);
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
      double a = m.checker.enabled() ? (jac ? checkerCoverage(m.checker, s.hit.uv, *jac) : m.checker.at(s.hit.uv))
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
        double fine = 1.0;
        if (m.skin_fine) fine += m.skin_fine_contrast * m.skin_fine->sample(s.hit.uv, fp);
        for (int ch = 0; ch < 3; ++ch) {
          double deep = 1.0;
          if (deep_rgb_[mi][size_t(ch)]) deep += m.skin_deep_contrast * deep_rgb_[mi][size_t(ch)]->sample(s.hit.uv, fp);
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

// --- LightGrid -----------------------------------------------------------------------------------------

void LightGrid::build(int width, int height, const std::function<Sample(double, double)>& trace,
                      const ShadingContext& shading) {
  gw_ = width / kCell + 2;
  gh_ = height / kCell + 2;
  nodes_.assign(size_t(gw_) * gh_, Node{});
  cv::parallel_for_(cv::Range(0, gh_), [&](const cv::Range& r) {
    for (int j = r.start; j < r.end; ++j) {
      for (int i = 0; i < gw_; ++i) {
        Node& n = nodes_[size_t(j) * gw_ + i];
        n.s = trace(double(i * kCell), double(j * kCell));
        if (n.s.valid()) n.e = shading.light(n.s);
      }
    }
  });
}

Irradiance LightGrid::irradiance(const Sample& s, double u, double v, const ShadingContext& shading) const {
  const int i = std::clamp(int(std::floor(u / kCell)), 0, gw_ - 2);
  const int j = std::clamp(int(std::floor(v / kCell)), 0, gh_ - 2);
  const double a = u / kCell - i, b = v / kCell - j;
  const Node* n[4] = {&nodes_[size_t(j) * gw_ + i], &nodes_[size_t(j) * gw_ + i + 1],
                      &nodes_[size_t(j + 1) * gw_ + i], &nodes_[size_t(j + 1) * gw_ + i + 1]};
  bool ok[4];
  int count = 0;
  for (int k = 0; k < 4; ++k) {
    const Sample& ns = n[k]->s;
    ok[k] = ns.object == s.object && ns.view == s.view && ns.hit.n.dot(s.hit.n) >= 0.9994;
    count += ok[k];
  }
  if (count == 4) {
    const double w[4] = {(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b};
    Irradiance e;
    for (int k = 0; k < 4; ++k) {
      e.diffuse += w[k] * n[k]->e.diffuse;
      e.specular += w[k] * n[k]->e.specular;
    }
    return e;
  }
  if (count == 3) {
    // Linear interpolation on the triangle of the three nodes on this surface (exact for linear E; never
    // extrapolates by more than one cell, unlike renormalised bilinear weights).
    int miss = 0;
    while (ok[miss]) ++miss;
    const int o = 3 - miss;            // the corner opposite the missing one (0↔3, 1↔2)
    const int ax = o ^ 1, ay = o ^ 2;  // its neighbours along x and along y
    const double fx = (o & 1) ? 1 - a : a, fy = (o & 2) ? 1 - b : b;
    Irradiance e;
    e.diffuse = n[o]->e.diffuse + fx * (n[ax]->e.diffuse - n[o]->e.diffuse) + fy * (n[ay]->e.diffuse - n[o]->e.diffuse);
    e.specular =
        n[o]->e.specular + fx * (n[ax]->e.specular - n[o]->e.specular) + fy * (n[ay]->e.specular - n[o]->e.specular);
    return e;
  }
  return shading.light(s);
}

Vec3 supersample(const ShadingContext& shading, const LightGrid& grid, int x, int y,
                 const std::function<Sample(double, double)>& trace) {
  struct Group {
    int object;
    uint8_t view;
    Irradiance e;
  };
  Group groups[16];
  int ng = 0;
  Vec3 acc = Vec3::Zero();
  constexpr int kN = 4;
  for (int b = 0; b < kN; ++b) {
    for (int a = 0; a < kN; ++a) {
      // Stratified jitter (deterministic per pixel): a regular grid would bias silhouette edges by up to
      // 1/8 px in a pattern-dependent way; jitter makes the coverage error zero-mean.
      const uint64_t h = splitmix64((uint64_t(y) << 32 | uint32_t(x)) * 16 + uint64_t(b * kN + a));
      const double ja = double(h & 0xFFFF) / 65536.0, jb = double((h >> 16) & 0xFFFF) / 65536.0;
      const double u = x + (a + ja) / kN - 0.5, v = y + (b + jb) / kN - 0.5;
      const Sample s = trace(u, v);
      if (!s.valid()) continue;
      int g = 0;
      while (g < ng && (groups[g].object != s.object || groups[g].view != s.view)) ++g;
      if (g == ng) groups[ng++] = Group{s.object, s.view, grid.irradiance(s, u, v, shading)};
      acc += shading.radiance(s, groups[g].e, nullptr);
    }
  }
  return acc / double(kN * kN);
}

// --- Parallel helpers & variable blur -------------------------------------------------------------------

int workerCount() { return std::max(1, cv::getNumThreads()); }

void parallelItems(int n, const std::function<void(int item, int worker)>& fn) {
  if (n <= 0) return;
  const int workers = std::max(1, std::min(n, workerCount()));
  std::atomic<int> next{0};
  cv::parallel_for_(
      cv::Range(0, workers),
      [&](const cv::Range& r) {
        for (int w = r.start; w < r.end; ++w)
          for (int i = next++; i < n; i = next++) fn(i, w);
      },
      workers);
}

VariableBlur::VariableBlur(const cv::Mat& img, const cv::Mat& sigma) : img_(img), sigma_(sigma) {
  double smin, smax;
  cv::minMaxLoc(sigma, &smin, &smax);
  if (smax < 0.05) {
    identity_ = true;
    return;
  }
  if (smin >= 0.25 && smax / smin < 1.15) {
    levels_ = {0.5 * (smin + smax)};
  } else {
    // Level 0 is "no blur" when some pixels need less than 0.25 px (a narrower Gaussian is a delta at pixel
    // sampling); the rest step by ×1.4, fine enough that blending two neighbours stays within ~1 % of the
    // true Gaussian's width.
    double l = smin < 0.25 ? 0.0 : smin;
    levels_.push_back(l);
    if (l == 0.0) l = 0.25;
    while (levels_.back() < smax) {
      levels_.push_back(std::max(l, levels_.back() * 1.4));
      l = levels_.back() * 1.4;
    }
  }
  halo_ = int(std::ceil(3.5 * levels_.back())) + 1;
}

void VariableBlur::rows(int y0, int y1, cv::Mat* out) const {
  const int h = img_.rows;
  if (identity_) {
    img_.rowRange(y0, y1).copyTo(*out);
    return;
  }
  const int ya = std::max(0, y0 - halo_), yb = std::min(h, y1 + halo_);
  const cv::Mat src = img_.rowRange(ya, yb);
  out->create(y1 - y0, img_.cols, img_.type());
  out->setTo(0);
  const int ch = img_.channels();
  cv::Mat blurred;
  for (size_t k = 0; k < levels_.size(); ++k) {
    // The unblurred level reads the source itself; the blurred levels go to their own buffer. (Assigning the
    // source to the output buffer once made every later GaussianBlur write into the shared input image: each
    // level blurred the previous one again and neighbouring strips' halo rows changed under them.)
    if (levels_[k] > 0) {
      const int ks = 2 * int(std::ceil(3.5 * levels_[k])) + 1;
      // ISOLATED: the halo rows are real pixels; reflection happens only at the true image border.
      cv::GaussianBlur(src, blurred, cv::Size(ks, ks), levels_[k], levels_[k], cv::BORDER_REFLECT | cv::BORDER_ISOLATED);
    }
    const cv::Mat& b = levels_[k] > 0 ? blurred : src;
    const double lo = k > 0 ? levels_[k - 1] : levels_[k];
    const double mid = levels_[k];
    const double hi = k + 1 < levels_.size() ? levels_[k + 1] : levels_[k];
    const bool single = levels_.size() == 1;
    for (int y = y0; y < y1; ++y) {
      const float* sg = sigma_.ptr<float>(y);
      const float* bs = b.ptr<float>(y - ya);
      float* dst = out->ptr<float>(y - y0);
      for (int x = 0; x < img_.cols; ++x) {
        double w = 1.0;
        if (!single) {
          const double sv = std::clamp(double(sg[x]), levels_.front(), levels_.back());
          w = 0;
          if (sv <= mid && sv >= lo) w = mid > lo ? (sv - lo) / (mid - lo) : 1.0;
          else if (sv > mid && sv <= hi) w = (hi - sv) / (hi - mid);
          if (k == 0 && sv <= mid) w = 1.0;
          if (w <= 0) continue;
        }
        for (int c = 0; c < ch; ++c) dst[x * ch + c] += float(w) * bs[x * ch + c];
      }
    }
  }
}

cv::Mat VariableBlur::all() const {
  cv::Mat out(img_.size(), img_.type());
  constexpr int kStrip = 64;
  const int n = (img_.rows + kStrip - 1) / kStrip;
  parallelItems(n, [&](int i, int) {
    const int y0 = i * kStrip, y1 = std::min(img_.rows, y0 + kStrip);
    cv::Mat rows;
    this->rows(y0, y1, &rows);
    rows.copyTo(out.rowRange(y0, y1));
  });
  return out;
}

}  // namespace mvhsi::sim
