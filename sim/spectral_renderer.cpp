// SPDX-License-Identifier: Apache-2.0
#include "sim/spectral_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "sim/light_grid.h"
#include "sim/parallel.h"
#include "sim/random.h"
#include "sim/scene_library.h"
#include "sim/tracer.h"
#include "sim/variable_blur.h"

namespace mvhsi::sim {

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

struct SpecSample {
  float weight = 1.0f;
  int16_t material = -1;
  float gd = 0, gs = 0;  // path factor × irradiance / E_ref (diffuse), × π (specular)
  float albedo = 0;      // flat materials (checker coverage and grain included)
  float u = 0, v = 0;    // surface coordinates (tissue texture, field)
  float px = 0, py = 0, pz = 0;
};
}  // namespace

double SampledSpectrum::at(double nm) const {
  if (values.empty() || nm < start_nm || nm > endNm()) return 0.0;
  const double x = (nm - start_nm) / step_nm;
  const size_t i = std::min(size_t(x), values.size() - 1);
  if (i + 1 >= values.size()) return values.back();
  const double a = x - double(i);
  return (1 - a) * values[i] + a * values[i + 1];
}

SampledSpectrum SampledSpectrum::halogen(double temperature_k) {
  SampledSpectrum s;
  s.start_nm = 380;
  s.step_nm = 1;
  for (int nm = 380; nm <= 780; ++nm) s.values.push_back(halogenRelative(nm, temperature_k));
  return s;
}

SampledSpectrum SampledSpectrum::band(double centre_nm, double fwhm_nm) {
  SampledSpectrum s;
  s.step_nm = std::min(0.25, fwhm_nm / 8);
  s.start_nm = centre_nm - 3 * fwhm_nm;
  for (double nm = s.start_nm; nm <= centre_nm + 3 * fwhm_nm + 1e-9; nm += s.step_nm)
    s.values.push_back(gaussianPassband(nm, centre_nm, fwhm_nm, 1.0));
  return s;
}

struct SpectralRenderer::Geometry {
  const Scene* scene = nullptr;
  int w = 0, h = 0;
  std::vector<uint32_t> offset;  // per pixel, size w*h + 1
  std::vector<SpecSample> samples;
  cv::Mat sigma, vignette;
  std::map<int, std::vector<uint32_t>> tissue;  // material → sample indices
  double state_time = std::numeric_limits<double>::quiet_NaN();
  std::map<int, std::vector<float>> sto2, thb, scatter;
  cv::Mat point, normal, view_id, object_id, dslr_uv;
  cv::Mat uv;  // CV_32FC2: surface coordinates of each pixel's centre ray (truth of uv-dependent fields)
};

SpectralRenderer::SpectralRenderer(std::shared_ptr<const Rig> rig, std::shared_ptr<const Scene> scene)
    : rig_(std::move(rig)), scene_(std::move(scene)) {
  white_ = whiteReferenceScene(*rig_);
}

SpectralRenderer::~SpectralRenderer() = default;

const CameraModel& SpectralRenderer::camera() const { return rig_->config().ccd.camera; }

const SpectralRenderer::Geometry& SpectralRenderer::geometry(bool white) {
  std::unique_ptr<Geometry>& slot = white ? white_geo_ : scene_geo_;
  if (slot) return *slot;
  auto g = std::make_unique<Geometry>();
  g->scene = white ? white_.get() : scene_.get();
  const CameraModel& cam = rig_->config().ccd.camera;
  g->w = cam.width;
  g->h = cam.height;
  const PixelRayMap rays(cam);
  std::vector<float> depth(size_t(g->w) * g->h);
  traceSamples(rays, g.get(), &depth);
  opticsMaps(rays, g.get(), depth);
  slot = std::move(g);
  return *slot;
}

namespace {

// The strips' samples in pixel order, each pixel's first sample in `offset`, and the tissue samples per
// material.
void collectSamples(const Scene& scene, std::vector<std::vector<SpecSample>>& strip_samples,
                    const std::vector<std::vector<uint32_t>>& strip_counts, size_t pixels,
                    std::vector<uint32_t>* offset, std::vector<SpecSample>* samples,
                    std::map<int, std::vector<uint32_t>>* tissue) {
  offset->resize(pixels + 1);
  uint32_t total = 0;
  size_t pix = 0;
  for (const auto& counts : strip_counts) {
    for (uint32_t c : counts) {
      (*offset)[pix] = total;
      total += c;
      ++pix;
    }
  }
  (*offset)[pix] = total;
  samples->reserve(total);
  for (auto& v : strip_samples) samples->insert(samples->end(), v.begin(), v.end());
  for (uint32_t i = 0; i < total; ++i) {
    const SpecSample& s = (*samples)[i];
    if (s.material >= 0 && scene.materials()[size_t(s.material)].kind == SpectralKind::Tissue) {
      (*tissue)[s.material].push_back(i);
    }
  }
}

}  // namespace

void SpectralRenderer::traceSamples(const PixelRayMap& rays, Geometry* g, std::vector<float>* depth) const {
  const Scene& scene = *g->scene;
  const CcdConfig& cc = rig_->config().ccd;
  const CameraModel& cam = cc.camera;
  const Tracer tracer(*rig_, scene);
  const Mat3 rt = cc.rotation.transpose();
  auto trace = [&](double u, double v) {
    const Vec3 d = rays.ray(u, v);
    return tracer.trace(cc.centre_mm, rt * d, d.z());
  };
  ShadingContext shading(*rig_, scene, 0.0, ShadingContext::kSpectral);
  shading.setFocalPx(cam.fx);
  LightGrid grid;
  grid.build(g->w, g->h, trace, shading);
  const double e_ref = shading.referenceIrradiance();
  const RealismConfig& realism = rig_->config().realism;
  auto make = [&](const Sample& s, const Irradiance& e, const Eigen::Matrix2d* jac, float weight) {
    SpecSample o;
    o.weight = weight;
    if (!s.valid()) return o;
    const Material& m = scene.materialOf(s.object);
    o.material = int16_t(scene.objects()[size_t(s.object)].material);
    o.gd = float(s.path_factor * e.diffuse / e_ref);
    o.gs = float(realism.specular ? s.path_factor * e.specular * M_PI / e_ref : 0.0);
    if (m.kind == SpectralKind::Flat) o.albedo = float(shading.albedoRgb(s, jac).x());
    if (m.kind == SpectralKind::Spectralon || m.kind == SpectralKind::HbFilm) o.albedo = 1.0f;
    o.u = float(s.hit.uv.x());
    o.v = float(s.hit.uv.y());
    o.px = float(s.hit.p.x());
    o.py = float(s.hit.p.y());
    o.pz = float(s.hit.p.z());
    return o;
  };
  // Strips of rows (one-row halo for the footprint Jacobian), each producing its pixels' samples in order.
  constexpr int kStrip = 32;
  const int strips = (g->h + kStrip - 1) / kStrip;
  auto strip_samples = std::vector<std::vector<SpecSample>>(size_t(strips));
  auto strip_counts = std::vector<std::vector<uint32_t>>(size_t(strips));
  g->point.create(g->h, g->w, CV_32FC3);
  g->normal.create(g->h, g->w, CV_32FC3);
  g->view_id.create(g->h, g->w, CV_8UC1);
  g->object_id.create(g->h, g->w, CV_8UC1);
  g->uv.create(g->h, g->w, CV_32FC2);
  auto buffers = std::vector<std::vector<Sample>>(size_t(workerCount()));
  parallelItems(strips, [&](int st, int worker) {
    std::vector<Sample>& buf = buffers[size_t(worker)];
    {
      const int y0 = st * kStrip, y1 = std::min(g->h, y0 + kStrip), rows = y1 - y0 + 2;
      buf.resize(size_t(kStrip + 2) * g->w);
      for (int r = 0; r < rows; ++r)
        for (int x = 0; x < g->w; ++x) buf[size_t(r) * g->w + x] = trace(x, y0 - 1 + r);
      auto& out = strip_samples[size_t(st)];
      auto& counts = strip_counts[size_t(st)];
      for (int y = y0; y < y1; ++y) {
        const Sample* row = &buf[size_t(y - y0 + 1) * g->w];
        const Sample* up = row - g->w;
        const Sample* down = row + g->w;
        for (int x = 0; x < g->w; ++x) {
          const Sample& s = row[x];
          auto same = [&](const Sample* o) { return o && o->object == s.object && o->view == s.view; };
          const Sample* left = x > 0 ? &row[x - 1] : nullptr;
          const Sample* right = x + 1 < g->w ? &row[x + 1] : nullptr;
          const size_t before = out.size();
          const size_t pix = size_t(y) * g->w + x;
          if (s.valid() && same(left) && same(right) && same(&up[x]) && same(&down[x])) {
            Eigen::Matrix2d jac;
            jac.col(0) = 0.5 * (right->hit.uv - left->hit.uv);
            jac.col(1) = 0.5 * (down[x].hit.uv - up[x].hit.uv);
            out.push_back(make(s, grid.irradiance(s, x, y, shading), &jac, 1.0f));
          } else if (s.valid() || (left && left->valid()) || (right && right->valid()) || up[x].valid() ||
                     down[x].valid()) {
            constexpr int kN = 4;
            for (int b = 0; b < kN; ++b)
              for (int a = 0; a < kN; ++a) {
                const uint64_t hh = splitmix64((uint64_t(y) << 32 | uint32_t(x)) * 16 + uint64_t(b * kN + a));
                const double ja = double(hh & 0xFFFF) / 65536.0, jb = double((hh >> 16) & 0xFFFF) / 65536.0;
                const double u = x + (a + ja) / kN - 0.5, v = y + (b + jb) / kN - 0.5;
                const Sample ss = trace(u, v);
                if (!ss.valid()) continue;
                out.push_back(make(ss, grid.irradiance(ss, u, v, shading), nullptr, 1.0f / (kN * kN)));
              }
            // Tissue state truth and the field use the centre ray; it is traced separately.
          }
          counts.push_back(uint32_t(out.size() - before));
          (*depth)[pix] = s.valid() ? float(s.unfolded_z) : float(cc.focus_distance_mm);
          g->view_id.at<uint8_t>(y, x) = s.valid() ? s.view : kNoView;
          g->object_id.at<uint8_t>(y, x) = uint8_t(s.valid() ? std::min(s.object + 1, 255) : 0);
          if (s.valid()) {
            g->point.at<cv::Vec3f>(y, x) =
                cv::Vec3f(float(s.hit.p.x()), float(s.hit.p.y()), float(s.hit.p.z()));
            g->normal.at<cv::Vec3f>(y, x) =
                cv::Vec3f(float(s.hit.n.x()), float(s.hit.n.y()), float(s.hit.n.z()));
            g->uv.at<cv::Vec2f>(y, x) = cv::Vec2f(float(s.hit.uv.x()), float(s.hit.uv.y()));
          } else {
            g->uv.at<cv::Vec2f>(y, x) = cv::Vec2f(kNaN, kNaN);
            g->point.at<cv::Vec3f>(y, x) = cv::Vec3f(kNaN, kNaN, kNaN);
            g->normal.at<cv::Vec3f>(y, x) = cv::Vec3f(kNaN, kNaN, kNaN);
          }
        }
      }
    }
  });
  collectSamples(scene, strip_samples, strip_counts, size_t(g->w) * g->h, &g->offset, &g->samples,
                 &g->tissue);
}

void SpectralRenderer::opticsMaps(const PixelRayMap& rays, Geometry* g,
                                  const std::vector<float>& depth) const {
  const CcdConfig& cc = rig_->config().ccd;
  const CameraModel& cam = cc.camera;
  const double v_mm = cam.fx * cc.pixel_pitch_mm;
  const double focus = cc.focus_distance_mm;
  const double f_lens = 1.0 / (1.0 / v_mm + 1.0 / focus);
  const double coc_scale = cc.defocus ? (f_lens / cc.f_number) * v_mm / cc.pixel_pitch_mm : 0.0;
  // Diffraction has its own switch, independent of ccd.defocus, like dslr.diffraction.
  const double sd = cc.diffraction ? 0.42 * 0.55e-3 * cc.f_number / cc.pixel_pitch_mm : 0.0;
  g->sigma.create(g->h, g->w, CV_32FC1);
  g->vignette.create(g->h, g->w, CV_32FC1);
  for (int y = 0; y < g->h; ++y)
    for (int x = 0; x < g->w; ++x) {
      const double z = std::max(1.0, double(depth[size_t(y) * g->w + x]));
      const double coc = coc_scale * std::abs(1.0 / focus - 1.0 / z);
      g->sigma.at<float>(y, x) =
          float(std::sqrt(sd * sd + cc.lens_blur_px * cc.lens_blur_px + 0.0625 * coc * coc));
      const Vec2 n = rays.normalized(x, y);
      g->vignette.at<float>(y, x) =
          cc.vignetting ? float(std::pow(1.0 / (1.0 + n.squaredNorm()), 0.5 * cc.vignetting_power)) : 1.0f;
    }
}

SpectralGrid SpectralRenderer::integrationGrid(const SpectralFrameRequest& r, const CcdConfig& ccd) {
  SpectralGrid g;
  if (r.illumination.values.empty()) return g;
  double lo = std::max(r.illumination.start_nm, 350.0), hi = std::min(r.illumination.endNm(), 1000.0);
  double step = std::min({r.step_nm, 1.0, r.illumination.step_nm});
  if (r.filter) {
    lo = std::max(lo, r.filter->centre_nm - 3.0 * r.filter->fwhm_nm);
    hi = std::min(hi, r.filter->centre_nm + 3.0 * r.filter->fwhm_nm);
    step = std::min(step, r.filter->fwhm_nm / 4.0);
  }
  if (!(hi > lo)) return g;
  const int n = int(std::floor((hi - lo) / step + 1e-9)) + 1;
  double wmax = 0;
  for (int k = 0; k < n; ++k) {
    const double nm = lo + k * step;
    double w = ccd.electrons_per_s_per_nm * r.illumination.at(nm) * ccdQuantumEfficiency(nm) * step;
    // Trapezoid end weights (the integrand is ~0 there for any passband, exact for a flat one).
    if (k == 0 || k == n - 1) w *= 0.5;
    if (r.filter)
      w *= gaussianPassband(nm, r.filter->centre_nm, r.filter->fwhm_nm, r.filter->peak_transmission);
    g.nm.push_back(nm);
    g.weight.push_back(w);
    wmax = std::max(wmax, w);
  }
  // Drop negligible weights (relative 1e-12): they cost time and change nothing.
  SpectralGrid out;
  for (size_t k = 0; k < g.nm.size(); ++k)
    if (g.weight[k] > 1e-12 * wmax) {
      out.nm.push_back(g.nm[k]);
      out.weight.push_back(g.weight[k]);
    }
  return out;
}

double SpectralRenderer::autoExposure(const SpectralFrameRequest& request, double fraction) const {
  const SpectralGrid g = integrationGrid(request, rig_->config().ccd);
  double rate = 0;
  for (size_t k = 0; k < g.nm.size(); ++k) rate += g.weight[k] * spectralonReflectance(g.nm[k]);
  if (!(rate > 0)) return 1.0;
  return fraction * rig_->config().ccd.full_well_e / rate;
}

StatusOr<cv::Mat> SpectralRenderer::signalRate(const SpectralFrameRequest& req) {
  if (!(req.step_nm > 0) || req.step_nm > 1.0) {
    return absl::InvalidArgumentError(
        fmt::format("ccd (sim): integration step must be in (0, 1] nm, got {}", req.step_nm));
  }
  std::lock_guard<std::mutex> lock(mutex_);
  Geometry& g = const_cast<Geometry&>(geometry(req.white_reference));
  const Scene& scene = *g.scene;
  const SpectralGrid grid = integrationGrid(req, rig_->config().ccd);
  const double wsum = grid.sum();
  double wspec = 0, wl = 0;
  for (size_t k = 0; k < grid.nm.size(); ++k) {
    wspec += grid.weight[k] * spectralonReflectance(grid.nm[k]);
    wl += grid.weight[k] * grid.nm[k];
  }
  const double centre_nm = wsum > 0 ? wl / wsum : 550.0;
  const spectral::ExtinctionTable table = spectral::ExtinctionTable::prahl();
  std::vector<double> film(scene.materials().size(), 0.0);
  for (size_t mi = 0; mi < scene.materials().size(); ++mi) {
    if (scene.materials()[mi].kind != SpectralKind::HbFilm) continue;
    for (size_t k = 0; k < grid.nm.size(); ++k)
      film[mi] += grid.weight[k] * filmReflectance(table, scene.materials()[mi], grid.nm[k]);
  }
  std::vector<float> reflect(g.samples.size(), 0.0f);
  if (wsum > 0) {
    // Flat and Spectralon samples.
    for (size_t i = 0; i < g.samples.size(); ++i) {
      const SpecSample& s = g.samples[i];
      if (s.material < 0) continue;
      const SpectralKind k = scene.materials()[size_t(s.material)].kind;
      if (k == SpectralKind::Flat) reflect[i] = float(s.albedo * wsum);
      if (k == SpectralKind::Spectralon) reflect[i] = float(s.albedo * wspec);
      if (k == SpectralKind::HbFilm) reflect[i] = float(film[size_t(s.material)]);
    }
    // Tissue: per-sample state at this time, batched band integral, texture at this band's blur length.
    if (!(g.state_time == req.time_s)) {
      for (const auto& tissue : g.tissue) {
        // Not a structured binding: clang 14 (Debian 12's, the fuzz build) cannot capture one in a lambda.
        const int mi = tissue.first;
        const std::vector<uint32_t>& idx = tissue.second;
        const Material& m = scene.materials()[size_t(mi)];
        auto& s2 = g.sto2[mi];
        auto& th = g.thb[mi];
        auto& sc = g.scatter[mi];
        s2.resize(idx.size());
        th.resize(idx.size());
        sc.resize(idx.size());
        cv::parallel_for_(cv::Range(0, int(idx.size())), [&](const cv::Range& r) {
          for (int j = r.start; j < r.end; ++j) {
            const SpecSample& s = g.samples[idx[size_t(j)]];
            const TissueState st =
                m.field ? m.field(Vec3(s.px, s.py, s.pz), Vec2(s.u, s.v), req.time_s) : m.nominal;
            s2[size_t(j)] = float(st.sto2);
            th[size_t(j)] = float(st.thb_uM);
            sc[size_t(j)] = float(st.scatter);
          }
        });
      }
      g.state_time = req.time_s;
    }
    for (const auto& tissue : g.tissue) {
      const int mi = tissue.first;  // see above
      const std::vector<uint32_t>& idx = tissue.second;
      const Material& m = scene.materials()[size_t(mi)];
      const TissueModel model(table, m.optics);
      const TissueBand band(model, grid);
      std::shared_ptr<const NoiseTexture> deep;
      if (m.skin_deep && rig_->config().realism.skin_texture) {
        const double sigma =
            rig_->config().realism.sss_blur ? diffusionLengthMm(model, centre_nm, m.nominal) : 0.0;
        const auto key = std::make_pair(mi, int(std::lround(sigma * 100)));
        auto it = blurred_.find(key);
        if (it == blurred_.end())
          it = blurred_.emplace(key, std::make_shared<NoiseTexture>(m.skin_deep->blurred(key.second / 100.0)))
                   .first;
        deep = it->second;
      }
      const bool fine = m.skin_fine && rig_->config().realism.skin_texture;
      const auto& s2 = g.sto2[mi];
      const auto& th = g.thb[mi];
      const auto& sc = g.scatter[mi];
      const double fp = rig_->config().target_distance_mm / camera().fx;
      constexpr int kChunk = 1024;
      const int chunks = int((idx.size() + kChunk - 1) / kChunk);
      cv::parallel_for_(cv::Range(0, chunks), [&](const cv::Range& r) {
        float out[kChunk];
        for (int c = r.start; c < r.end; ++c) {
          const size_t b = size_t(c) * kChunk, n = std::min<size_t>(kChunk, idx.size() - b);
          band.integrate(&s2[b], &th[b], &sc[b], int(n), out);
          for (size_t j = 0; j < n; ++j) {
            const SpecSample& s = g.samples[idx[b + j]];
            double tex = 1.0;
            if (fine) tex *= 1.0 + m.skin_fine_contrast * m.skin_fine->sample(Vec2(s.u, s.v), fp);
            if (deep) tex *= 1.0 + m.skin_deep_contrast * deep->sample(Vec2(s.u, s.v), fp);
            reflect[idx[b + j]] = float(out[j] * tex);
          }
        }
      });
    }
  }
  cv::Mat rate(g.h, g.w, CV_32FC1);
  cv::parallel_for_(cv::Range(0, g.h), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) {
      float* row = rate.ptr<float>(y);
      for (int x = 0; x < g.w; ++x) {
        const size_t p = size_t(y) * g.w + x;
        double acc = 0;
        for (uint32_t i = g.offset[p]; i < g.offset[p + 1]; ++i) {
          const SpecSample& s = g.samples[i];
          acc += s.weight * (s.gd * reflect[i] + s.gs * wsum);
        }
        row[x] = float(acc);
      }
    }
  });
  cv::Mat blurred = variableBlur(rate, g.sigma);
  return cv::Mat(blurred.mul(g.vignette));
}

StatusOr<cv::Mat> SpectralRenderer::render(const SpectralFrameRequest& req) {
  const CcdConfig& cc = rig_->config().ccd;
  const cv::Size sensor(cc.camera.width, cc.camera.height);
  if (req.bit_depth != 12 && req.bit_depth != 16) {
    return absl::InvalidArgumentError(
        fmt::format("ccd (sim): bit depth must be 12 or 16, got {}", req.bit_depth));
  }
  if (req.binning != 1 && req.binning != 2 && req.binning != 4 && req.binning != 8) {
    return absl::InvalidArgumentError(
        fmt::format("ccd (sim): binning must be 1, 2, 4 or 8, got {}", req.binning));
  }
  if (!(req.exposure_s > 0) || !(req.gain > 0)) {
    return absl::OutOfRangeError(
        fmt::format("ccd (sim): exposure ({} s) and gain ({}) must be positive", req.exposure_s, req.gain));
  }
  const cv::Rect roi = req.roi.empty() ? cv::Rect(0, 0, sensor.width, sensor.height) : req.roi;
  if (roi.x < 0 || roi.y < 0 || roi.x + roi.width > sensor.width || roi.y + roi.height > sensor.height ||
      roi.width < req.binning || roi.height < req.binning) {
    return absl::OutOfRangeError(
        fmt::format("ccd (sim): ROI {}x{}+{}+{} is not inside the {}x{} sensor (binning {})", roi.width,
                    roi.height, roi.x, roi.y, sensor.width, sensor.height, req.binning));
  }
  MVHSI_ASSIGN_OR_RETURN(const cv::Mat rate, signalRate(req));
  const int b = req.binning;
  const int ow = roi.width / b, oh = roi.height / b;
  const int max_dn = (1 << req.bit_depth) - 1;
  const double e_per_dn = cc.full_well_e / 4095.0 * (4096.0 / double(1 << req.bit_depth)) / req.gain;
  const double bias = cc.bias_dn_12bit * double(1 << req.bit_depth) / 4096.0;
  const double dark = cc.dark_e_per_s * req.exposure_s * b * b;
  cv::Mat out(oh, ow, CV_16UC1);
  cv::parallel_for_(cv::Range(0, oh), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) {
      uint16_t* o = out.ptr<uint16_t>(y);
      for (int x = 0; x < ow; ++x) {
        double e = 0;
        for (int j = 0; j < b; ++j) {
          const float* row = rate.ptr<float>(roi.y + y * b + j) + roi.x + x * b;
          for (int i = 0; i < b; ++i) e += std::min(double(row[i]) * req.exposure_s, cc.full_well_e);
        }
        e += dark;
        if (cc.noise) {
          double z[3];
          normal3(hashKey(req.seed, 0xCCD0, uint64_t(y) * ow + x), z);
          e += std::sqrt(std::max(e, 0.0)) * z[0] + cc.read_noise_e * z[1];
        }
        o[x] = uint16_t(std::clamp(std::round(bias + e / e_per_dn), 0.0, double(max_dn)));
      }
    }
  });
  return out;
}

SpectralTruth SpectralRenderer::truth(double time_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  Geometry& gg = const_cast<Geometry&>(geometry(false));
  if (gg.dslr_uv.empty()) {
    const Scene& scene = *gg.scene;
    // Co-registration truth: where each CCD pixel's surface point appears in the DSLR centre view.
    gg.dslr_uv.create(gg.h, gg.w, CV_32FC2);
    const CameraModel& dcam = rig_->config().dslr.camera;
    const Tracer dtracer(*rig_, scene);
    cv::parallel_for_(cv::Range(0, gg.h), [&](const cv::Range& r) {
      for (int y = r.start; y < r.end; ++y)
        for (int x = 0; x < gg.w; ++x) {
          const cv::Vec3f p = gg.point.at<cv::Vec3f>(y, x);
          cv::Vec2f out(kNaN, kNaN);
          Vec2 uv;
          Vec3 dir;
          if (std::isfinite(p[0]) && dcam.project(Vec3(p[0], p[1], p[2]), &uv) && uv.x() >= -0.5 &&
              uv.y() >= -0.5 && uv.x() <= dcam.width - 0.5 && uv.y() <= dcam.height - 0.5 &&
              dcam.pixelRay(uv, &dir)) {
            const Sample s = dtracer.trace(Vec3::Zero(), dir, dir.z());
            if (s.valid() && s.view == 0 && (s.hit.p - Vec3(p[0], p[1], p[2])).norm() < 2e-3) {
              out = cv::Vec2f(float(uv.x()), float(uv.y()));
            }
          }
          gg.dslr_uv.at<cv::Vec2f>(y, x) = out;
        }
    });
  }
  const Geometry& g = gg;
  SpectralTruth t;
  t.point = g.point.clone();
  t.normal = g.normal.clone();
  t.view_id = g.view_id.clone();
  t.object_id = g.object_id.clone();
  t.dslr_uv = g.dslr_uv.clone();
  t.sto2.create(g.h, g.w, CV_32FC1);
  t.thb.create(g.h, g.w, CV_32FC1);
  t.scatter.create(g.h, g.w, CV_32FC1);
  const Scene& scene = *g.scene;
  for (int y = 0; y < g.h; ++y)
    for (int x = 0; x < g.w; ++x) {
      float s2 = kNaN, th = kNaN, sc = kNaN;
      const int obj = int(g.object_id.at<uint8_t>(y, x)) - 1;
      if (obj >= 0 && scene.materialOf(obj).kind == SpectralKind::Tissue) {
        const Material& m = scene.materialOf(obj);
        const cv::Vec3f p = g.point.at<cv::Vec3f>(y, x);
        const cv::Vec2f q = g.uv.at<cv::Vec2f>(y, x);
        const Vec2 uv(q[0], q[1]);
        const TissueState st = m.field ? m.field(Vec3(p[0], p[1], p[2]), uv, time_s) : m.nominal;
        s2 = float(st.sto2);
        th = float(st.thb_uM);
        sc = float(st.scatter);
      }
      t.sto2.at<float>(y, x) = s2;
      t.thb.at<float>(y, x) = th;
      t.scatter.at<float>(y, x) = sc;
    }
  return t;
}

}  // namespace mvhsi::sim
