// SPDX-License-Identifier: Apache-2.0
#include "sim/dslr_renderer.h"

#include <opencv2/imgproc.hpp>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>

#include "sim/light_grid.h"
#include "sim/parallel.h"
#include "sim/random.h"
#include "sim/spectral_model.h"
#include "sim/tracer.h"
#include "sim/variable_blur.h"

namespace mvhsi::sim {

CameraModel scaledCamera(const CameraModel& c, cv::Size size) {
  if (size.width <= 0 || size.height <= 0 || (size.width == c.width && size.height == c.height)) return c;
  CameraModel s = c;
  const double sx = double(size.width) / c.width, sy = double(size.height) / c.height;
  s.width = size.width;
  s.height = size.height;
  s.fx = c.fx * sx;
  s.fy = c.fy * sy;
  s.skew = c.skew * sx;
  s.cx = (c.cx + 0.5) * sx - 0.5;
  s.cy = (c.cy + 0.5) * sy - 0.5;
  return s;
}

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

struct Context {
  const Rig& rig;
  const Scene& scene;
  Tracer tracer;
  CameraModel cam;
  PixelRayMap rays;
  ShadingContext shading;
  LightGrid grid;
};

Sample traceAt(const Context& c, double u, double v) {
  const Vec3 d = c.rays.ray(u, v);
  return c.tracer.trace(Vec3::Zero(), d, d.z());
}

// Odd pixels between two samples on one plane (same object, view and mirror path, equal normals) are
// interpolated instead of traced: the midpoint of two points on a plane lies on it, so the sample stays
// exactly on the surface with the exact normal, and it is displaced along the plane only by the second-order
// perspective and distortion terms over ±1 px (≈ 1e-5 mm, ~1e-4 px at the default rig). Curved surfaces
// (cylinder, wound, fingers) fail the test and are traced: a chord midpoint would sit off the surface by
// the sagitta |Δn|·|Δp|/8 (4e-5 mm on the Ø 57.7 mm cylinder), which we do not accept in the ground truth.
// The primary rays are ~35 % of a board render; with odd rows interpolated the same way from the rows
// above and below, a plane is traced at one pixel in four.
[[gnu::always_inline]] inline bool midpointOnPlane(const Sample& a, const Sample& b, Sample* out) {
  if (!a.valid() || a.object != b.object || a.view != b.view || a.bounces != b.bounces) return false;
  if ((a.hit.n - b.hit.n).squaredNorm() > 1e-24) return false;
  *out = a;
  out->hit.t = 0.5 * (a.hit.t + b.hit.t);
  out->hit.p = 0.5 * (a.hit.p + b.hit.p);
  out->hit.uv = 0.5 * (a.hit.uv + b.hit.uv);
  out->dir = (a.dir + b.dir).normalized();
  out->unfolded_z = 0.5 * (a.unfolded_z + b.unfolded_z);
  return true;
}

// Odd pixels (and rows) on a smooth curved patch (Hit::patch) are interpolated too, from the four traced
// samples at −3, −1, +1 and +3 px: their cubic midpoint, projected onto the surface by its shape
// (Shape::surfaceAt), so the sample lies exactly on the surface with its exact normal. It is displaced along
// the surface from the hit of its own pixel ray by the cubic's error, 3/8 of the pixel → surface map's fourth
// derivative: ~1e-7 mm at full size on the crater, whose quartic profile has the largest. Accepted only
// where the map is smooth over the six pixels: the gap between the cubic and the linear midpoint (the map's
// second-order term |p''|/2) at most 2 % of the footprint |p'|, and its third difference as small as a map
// whose derivatives shrink by that ratio (ρ = |p''|/|p'| ≤ 0.04) would give; at silhouettes, creases and
// grazing views the test fails and the pixel is traced. On a quarter-size wound shot, where the fourth-order
// term is 64 times larger relative to the footprint, the worst is 4e-4 of a footprint, float storage
// included, against the planes' 2e-3 (DslrRender.InterpolatedWoundSamplesLieAtTheHitOfTheirOwnPixelRay).
// As for planes, objects between the neighbours are not looked for: one narrower than the 2 px between
// them would be missed. The foot is ~80 % of the wound scene's pixels; it is traced at one in four.
[[gnu::always_inline]] inline bool midpointOnCurve(const Scene& scene, const Sample& s0, const Sample& s1,
                                                   const Sample& s2, const Sample& s3, Sample* out) {
  if (!s1.valid()) return false;
  const int obj = s1.object;
  const Shape& shape = *scene.objects()[size_t(obj)].shape;
  if (!shape.hasSurfaceAt()) return false;
  const uint8_t patch = s1.hit.patch;
  for (const Sample* s : {&s0, &s2, &s3}) {
    if (s->object != obj || s->view != s1.view || s->bounces != s1.bounces || s->hit.patch != patch ||
        s->hit.back != s1.hit.back)
      return false;  // also when s is invalid: its object is −1
  }
  auto midCubic = []<class T>(const T& a, const T& b, const T& c, const T& d) -> T {
    return (9.0 / 16.0) * (b + c) - (1.0 / 16.0) * (a + d);
  };
  const Vec3 linear = 0.5 * (s1.hit.p + s2.hit.p);
  const Vec3 cubic = midCubic(s0.hit.p, s1.hit.p, s2.hit.p, s3.hit.p);
  const double step2 = (s2.hit.p - s1.hit.p).squaredNorm();  // (2·|p'|)²
  constexpr double kRatio = 0.04;                            // ρ
  // |cubic − linear| ≈ |p''|/2 ≤ ρ/2·|p'|  ⇔  |…|² ≤ (ρ/4)²·step2.
  if ((cubic - linear).squaredNorm() > (kRatio * kRatio / 16.0) * step2) return false;
  // Third difference over spacing 2: 8·p''' with |p'''| ≤ ρ²·|p'|  ⇔  |Δ³|² ≤ (4ρ²)²·step2.
  const Vec3 d3 = (s3.hit.p - s0.hit.p) - 3.0 * (s2.hit.p - s1.hit.p);
  if (d3.squaredNorm() > (16.0 * kRatio * kRatio * kRatio * kRatio) * step2) return false;
  const Vec3 dir = midCubic(s0.dir, s1.dir, s2.dir, s3.dir).normalized();
  Hit h;
  if (!shape.surfaceAt(cubic, dir, patch, &h)) return false;
  *out = s1;
  out->hit = h;
  out->hit.object = obj;
  out->hit.t = midCubic(s0.hit.t, s1.hit.t, s2.hit.t, s3.hit.t);
  out->dir = dir;
  out->unfolded_z = midCubic(s0.unfolded_z, s1.unfolded_z, s2.unfolded_z, s3.unfolded_z);
  return true;
}

// Radiance → electrons (clamped to the full well) → shot and read noise → DN (round half up, clamped), for
// the three channels of one pixel together: SSE lanes where available, the same float operations in order
// otherwise (so the two give the same DN).
class SensorLanes {
 public:
  SensorLanes(double full_well_e, double read_noise_e, double dn_per_e, int max_dn)
      : full_well_(float(full_well_e)),
        read2_(float(read_noise_e * read_noise_e)),
        dn_per_e_(float(dn_per_e)),
        max_dn_(float(max_dn)) {}
  // rad: 3 floats (B, G, R); z: 4 standard normals (the 4th unused; all 0 without noise); dn: 4 outputs.
  void toDn(const float* rad, float gain, const float* z, int* dn) const {
#if defined(__SSE2__)
    const __m128 r = _mm_set_ps(0.0f, rad[2], rad[1], rad[0]);
    __m128 e = _mm_mul_ps(r, _mm_set1_ps(gain));
    e = _mm_min_ps(_mm_max_ps(e, _mm_setzero_ps()), _mm_set1_ps(full_well_));
    e = _mm_add_ps(e, _mm_mul_ps(_mm_sqrt_ps(_mm_add_ps(e, _mm_set1_ps(read2_))), _mm_loadu_ps(z)));
    __m128 d =
        _mm_add_ps(_mm_max_ps(_mm_mul_ps(e, _mm_set1_ps(dn_per_e_)), _mm_setzero_ps()), _mm_set1_ps(0.5f));
    d = _mm_min_ps(d, _mm_set1_ps(max_dn_));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dn), _mm_cvttps_epi32(d));
#else
    for (int ch = 0; ch < 4; ++ch) {
      const float r = ch < 3 ? rad[ch] : 0.0f;
      float e = std::min(std::max(r * gain, 0.0f), full_well_);
      e = e + std::sqrt(e + read2_) * z[ch];
      const float d = std::min(std::max(e * dn_per_e_, 0.0f) + 0.5f, max_dn_);
      dn[ch] = int(d);
    }
#endif
  }

 private:
  float full_well_, read2_, dn_per_e_, max_dn_;
};

// sRGB encoding of a 12-bit linear raw value, as a table.
std::vector<uint8_t> srgbTable(int max_dn) {
  std::vector<uint8_t> t(size_t(max_dn) + 1);
  for (int i = 0; i <= max_dn; ++i) {
    const double x = double(i) / max_dn;
    const double y = x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
    t[size_t(i)] = uint8_t(std::lround(std::clamp(y, 0.0, 1.0) * 255.0));
  }
  return t;
}

// Optics blur per pixel: thin-lens defocus (object distance = unfolded axial distance) ⊕ diffraction ⊕ lens
// aberrations. Blur-circle diameter c = A·v·|1/z_f − 1/z|; a uniform disc of diameter c has per-axis σ = c/4.
struct OpticsBlur {
  OpticsBlur(const DslrConfig& dc, const CameraModel& cam, double aperture_f) {
    focus = dc.focus_distance_mm;
    const double v_mm = cam.fx * dc.pixel_pitch_mm;          // principal distance
    const double f_lens = 1.0 / (1.0 / v_mm + 1.0 / focus);  // focal length focused at `focus`
    const double aperture_mm = f_lens / aperture_f;
    coc_scale_px = dc.defocus ? aperture_mm * v_mm / dc.pixel_pitch_mm : 0.0;
    const double sigma_diff = dc.diffraction ? 0.42 * 0.55e-3 * aperture_f / dc.pixel_pitch_mm : 0.0;
    sigma_fixed2 = sigma_diff * sigma_diff + dc.lens_blur_px * dc.lens_blur_px;
  }
  float sigmaPx(const Sample& s) const {
    const double z = s.valid() ? std::max(1.0, s.unfolded_z) : focus;
    const double coc = coc_scale_px * std::abs(1.0 / focus - 1.0 / z);
    return float(std::sqrt(sigma_fixed2 + 0.0625 * coc * coc));
  }
  double focus, coc_scale_px, sigma_fixed2;
};

// The samples of one strip's rows, in a ring of eight rows: the row above, the current one and the one below
// for the footprint Jacobian, and the even rows two above and two and four below, the cubic's nodes for the
// odd row below (8 × 4288 samples per worker instead of a whole strip's).
// Odd rows are interpolated from the even rows around them wherever midpointOnPlane or midpointOnCurve allows
// (as odd pixels are within a row), so planes and smooth curved patches are traced at one pixel in four. A
// row's samples depend on the row alone, never on the strip it is computed for: even rows (also those beyond
// the image's edges) are traced, an odd row is interpolated from its even neighbours (the last row is
// traced), so the halo rows two strips share are identical in both.
class SampleRing {
 public:
  static constexpr int kRows = 8;
  SampleRing(const Context& c, std::vector<Sample>& buf, int y0) : c_(c), w_(c.cam.width), h_(c.cam.height) {
    buf.resize(size_t(kRows) * w_);
    buf_ = buf.data();
    traced_to_ = y0 - 6;
    ready_ = y0 - 2;
  }
  const Sample* row(int y) const { return &buf_[size_t(y & (kRows - 1)) * w_]; }
  // Makes every row up to y available.
  void ensure(int y) {
    while (ready_ < y) {
      const int next = ready_ + 1;
      if ((next & 1) == 0) {
        traceEvenRowsTo(next);
      } else if (next + 1 >= h_) {
        traceRow(next);  // the last row: no even row below it inside the image to interpolate from
      } else {
        traceEvenRowsTo(next + 3);
        interpolateRow(next);
      }
      ready_ = next;
    }
  }

 private:
  Sample* mutableRow(int y) { return &buf_[size_t(y & (kRows - 1)) * w_]; }
  void traceRow(int y) {
    Sample* r = mutableRow(y);
    for (int x = 0; x < w_; x += 2) r[x] = traceAt(c_, x, y);
    if ((w_ & 1) == 0) r[w_ - 1] = traceAt(c_, w_ - 1, y);
    for (int x = 1; x + 1 < w_; x += 2) {
      if (midpointOnPlane(r[x - 1], r[x + 1], &r[x])) continue;
      if (x >= 3 && x + 3 < w_ && midpointOnCurve(c_.scene, r[x - 3], r[x - 1], r[x + 1], r[x + 3], &r[x]))
        continue;
      r[x] = traceAt(c_, x, y);
    }
  }
  void interpolateRow(int y) {
    Sample* r = mutableRow(y);
    const Sample* above2 = row(y - 3);
    const Sample* above = row(y - 1);
    const Sample* below = row(y + 1);
    const Sample* below2 = row(y + 3);
    for (int x = 0; x < w_; ++x) {
      if (midpointOnPlane(above[x], below[x], &r[x])) continue;
      if (midpointOnCurve(c_.scene, above2[x], above[x], below[x], below2[x], &r[x])) continue;
      r[x] = traceAt(c_, x, y);
    }
  }
  // Even rows are traced in order; `traced_to_` is the last one in the ring.
  void traceEvenRowsTo(int y) {
    while (traced_to_ < y) traceRow(traced_to_ += 2);
  }

  const Context& c_;
  const int w_, h_;
  Sample* buf_;
  int traced_to_;
  int ready_;  // the last row in the ring
};

void writeTruth(const ShadingContext& shading, const Sample& s, int y, int x, DslrShot* shot) {
  shot->view_id.at<uint8_t>(y, x) = s.valid() ? s.view : kNoView;
  shot->object_id.at<uint8_t>(y, x) = uint8_t(s.valid() ? std::min(s.object + 1, 255) : 0);
  if (s.valid()) {
    shot->point.at<cv::Vec3f>(y, x) = cv::Vec3f(float(s.hit.p.x()), float(s.hit.p.y()), float(s.hit.p.z()));
    shot->normal.at<cv::Vec3f>(y, x) = cv::Vec3f(float(s.hit.n.x()), float(s.hit.n.y()), float(s.hit.n.z()));
    shot->sto2.at<float>(y, x) = float(shading.sto2(s));
  } else {
    shot->point.at<cv::Vec3f>(y, x) = cv::Vec3f(kNaN, kNaN, kNaN);
    shot->normal.at<cv::Vec3f>(y, x) = cv::Vec3f(kNaN, kNaN, kNaN);
    shot->sto2.at<float>(y, x) = kNaN;
  }
}

// Radiance, blur width and (with `truth`) the ground truth of one row. Pixels on one surface with all four
// neighbours are shaded once with the checkerboard box-filtered over their footprint; pixels next to an
// object or view boundary are supersampled.
void shadeRow(const Context& c, const SampleRing& ring, const OpticsBlur& optics, int y, cv::Mat* radiance,
              cv::Mat* sigma, DslrShot* truth) {
  const int w = c.cam.width;
  const Sample* row = ring.row(y);
  const Sample* up = ring.row(y - 1);
  const Sample* down = ring.row(y + 1);
  auto* rad = radiance->ptr<cv::Vec3f>(y);
  auto* sg = sigma->ptr<float>(y);
  for (int x = 0; x < w; ++x) {
    const Sample& s = row[x];
    const Sample* left = x > 0 ? &row[x - 1] : nullptr;
    const Sample* right = x + 1 < w ? &row[x + 1] : nullptr;
    auto same = [&](const Sample* o) { return o && o->object == s.object && o->view == s.view; };
    Vec3 l;
    if (s.valid() && same(left) && same(right) && same(&up[x]) && same(&down[x])) {
      Eigen::Matrix2d jac;
      jac.col(0) = 0.5 * (right->hit.uv - left->hit.uv);
      jac.col(1) = 0.5 * (down[x].hit.uv - up[x].hit.uv);
      const Irradiance e = c.grid.irradiance(s, x, y, c.shading);
      l = c.shading.radiance(s, e, &jac);
    } else if (s.valid() || (left && left->valid()) || (right && right->valid()) || up[x].valid() ||
               down[x].valid()) {
      l = supersample(c.shading, c.grid, x, y, [&](double u, double v) { return traceAt(c, u, v); });
    } else {
      l = Vec3::Zero();
    }
    rad[x] = cv::Vec3f(float(l.x()), float(l.y()), float(l.z()));
    sg[x] = optics.sigmaPx(s);
    if (truth) writeTruth(c.shading, s, y, x, truth);
  }
}

// Vignetting, exposure, shot and read noise and the 12-bit raw value of every pixel, written as the output
// encoding (sRGB 8-bit or linear 16-bit) or, with a Bayer sensor, as the RGGB mosaic.
class SensorStage {
 public:
  SensorStage(const Context& c, const DslrConfig& dc, const DslrShotOptions& options)
      : c_(c),
        dc_(dc),
        options_(options),
        w_(c.cam.width),
        h_(c.cam.height),
        max_dn_((1 << dc.raw_bits) - 1),
        lut_(srgbTable(max_dn_)),
        scale16_(65535.0 / max_dn_),
        sensor_(dc.full_well_e, dc.read_noise_e,
                double(max_dn_) / dc.full_well_e * double(options.iso) / dc.base_iso,
                max_dn_) {  // no noise: all z are 0
    const double exposure = (options.shutter_s / dc.ref_shutter_s) *
                            (dc.ref_aperture_f / options.aperture_f) *
                            (dc.ref_aperture_f / options.aperture_f);
    e_white_ = dc.white_level * dc.full_well_e * exposure;  // electrons for relative radiance 1
    // Relative illumination cos^p(field angle) as a table in r² = x²+y² (normalised): smooth, so 4096 linear
    // entries reproduce it to < 1e-6.
    vig_lut_.assign(4097, 1.0f);
    for (const Vec2& corner : {Vec2(0, 0), Vec2(w_ - 1, 0), Vec2(0, h_ - 1), Vec2(w_ - 1, h_ - 1)})
      r2_max_ = std::max(r2_max_, c.rays.normalized(corner.x(), corner.y()).squaredNorm());
    r2_max_ *= 1.05;
    if (dc.vignetting)
      for (int i = 0; i <= 4096; ++i)
        vig_lut_[size_t(i)] = float(std::pow(1.0 / (1.0 + r2_max_ * i / 4096.0), 0.5 * dc.vignetting_power));
  }

  // Rows [y0, y1) of the blurred radiance; `mosaic` (with a Bayer sensor) or `image` receives them.
  void expose(const cv::Mat& blurred, int y0, int y1, cv::Mat* mosaic, cv::Mat* image) const {
    std::vector<double> gain(size_t(w_) + kVigStep, e_white_);  // electrons per unit radiance along the row
    for (int y = y0; y < y1; ++y) {
      const auto* rad = blurred.ptr<cv::Vec3f>(y - y0);
      uint16_t* mo = dc_.bayer ? mosaic->ptr<uint16_t>(y) : nullptr;
      auto* out8 = !dc_.bayer && !options_.sixteen_bit ? image->ptr<cv::Vec3b>(y) : nullptr;
      auto* out16 = !dc_.bayer && options_.sixteen_bit ? image->ptr<cv::Vec3w>(y) : nullptr;
      if (dc_.vignetting) rowGain(y, &gain);
      // Electrons → DN for all three channels of a pixel at once, in float lanes (B, G, R, unused): float
      // keeps 24 bits, < 1e-3 DN at the 12-bit scale, far below the shot noise it carries. The draws use the
      // counter hash's bits directly (they are already mixed: no second splitmix64).
      for (int x = 0; x < w_; ++x) {
        float z[4] = {0, 0, 0, 0};
        if (dc_.noise) normal3fast_.fromBits(hashKey(options_.seed, 0xD51A, uint64_t(y) * w_ + x), z);
        int dn[4];
        sensor_.toDn(&rad[x][0], float(gain[size_t(x)]), z, dn);
        if (mo) {
          // RGGB: R at (even, even), B at (odd, odd), G elsewhere; channel index in B,G,R order.
          const int bayer_ch = ((y & 1) == 0) ? ((x & 1) == 0 ? 2 : 1) : ((x & 1) == 0 ? 1 : 0);
          mo[x] = uint16_t(dn[bayer_ch]);
        } else if (out8) {
          out8[x] = cv::Vec3b(lut_[size_t(dn[0])], lut_[size_t(dn[1])], lut_[size_t(dn[2])]);
        } else {
          for (int ch = 0; ch < 3; ++ch) out16[x][ch] = cv::saturate_cast<uint16_t>(dn[ch] * scale16_);
        }
      }
    }
  }

  // The demosaiced mosaic in the output encoding.
  void demosaic(const cv::Mat& mosaic, cv::Mat* image, const std::function<cv::Mat&()>& output8) const {
    // OpenCV names Bayer patterns by the second row; our RGGB layout is its "BayerBG".
    cv::Mat raw3;
    cv::demosaicing(mosaic, raw3, cv::COLOR_BayerBG2BGR);
    if (options_.sixteen_bit) {
      raw3.convertTo(*image, CV_16UC3, scale16_);
      return;
    }
    *image = output8();
    parallelItems((h_ + 63) / 64, [&](int st, int) {
      for (int y = st * 64; y < std::min(h_, st * 64 + 64); ++y) {
        const auto* in = raw3.ptr<cv::Vec3w>(y);
        auto* out = image->ptr<cv::Vec3b>(y);
        for (int x = 0; x < w_; ++x)
          for (int ch = 0; ch < 3; ++ch) out[x][ch] = lut_[std::min<size_t>(in[x][ch], size_t(max_dn_))];
      }
    });
  }

 private:
  static constexpr int kVigStep = 16;
  // cos^p of the field angle at every kVigStep-th pixel, linear in between: its curvature is O(1) in
  // normalised units, so the chord error over 16 px (0.005 normalised) is < 1e-5 relative.
  void rowGain(int y, std::vector<double>* gain) const {
    auto vigAt = [&](int x) {
      const double t = std::min(c_.rays.approximate(x, y).squaredNorm() / r2_max_, 1.0) * 4096.0;
      const int i = std::min(int(t), 4095);
      return vig_lut_[size_t(i)] + (t - i) * (vig_lut_[size_t(i) + 1] - vig_lut_[size_t(i)]);
    };
    double v0 = vigAt(0);
    for (int x0 = 0; x0 < w_; x0 += kVigStep) {
      const int x1 = std::min(x0 + kVigStep, w_ - 1);
      const double v1 = x1 > x0 ? vigAt(x1) : v0;
      for (int x = x0; x < x0 + kVigStep && x < w_; ++x)
        (*gain)[size_t(x)] = e_white_ * (v0 + (v1 - v0) * (x - x0) / std::max(1, x1 - x0));
      v0 = v1;
    }
  }

  const Context& c_;
  const DslrConfig& dc_;
  const DslrShotOptions& options_;
  const int w_, h_;
  const int max_dn_;
  const std::vector<uint8_t> lut_;
  const double scale16_;
  const SensorLanes sensor_;
  const Normal3Table normal3fast_;
  double e_white_ = 0;
  double r2_max_ = 0;
  std::vector<float> vig_lut_;
};

}  // namespace

StatusOr<DslrShot> renderDslr(const Rig& rig, const Scene& scene, const DslrShotOptions& options) {
  DslrRenderer renderer;
  return renderer.render(rig, scene, options);
}

cv::Mat& DslrRenderer::outputImage(int rows, int cols, int type) {
  // A reference count of 1 means only this renderer still holds the previous shot's image (the caller
  // dropped it), so it can be written again instead of first-touching a fresh 36 MB image. Nobody else can
  // raise the count meanwhile; a caller still holding it gets a new image.
  if (!(output_.u && output_.u->refcount == 1 && output_.rows == rows && output_.cols == cols &&
        output_.type() == type)) {
    output_ = cv::Mat(rows, cols, type);
  }
  return output_;
}

StatusOr<DslrShot> DslrRenderer::render(const Rig& rig, const Scene& scene, const DslrShotOptions& options) {
  const DslrConfig& dc = rig.config().dslr;
  const CameraModel cam = scaledCamera(dc.camera, options.size);
  MVHSI_RETURN_IF_ERROR(cam.validate("dslr (sim)"));
  if (!(options.shutter_s > 0) || !(options.aperture_f > 0) || options.iso <= 0) {
    return absl::InvalidArgumentError(
        fmt::format("dslr (sim): shutter {} s, f/{} and ISO {} must all be positive", options.shutter_s,
                    options.aperture_f, options.iso));
  }
  const int w = cam.width, h = cam.height;
  Context c{rig,
            scene,
            Tracer(rig, scene),
            cam,
            PixelRayMap(cam),
            ShadingContext(rig, scene, options.time_s, ShadingContext::kDslr, &skin_textures_),
            LightGrid()};
  // 1. Lighting nodes.
  c.grid.build(
      w, h, [&](double u, double v) { return traceAt(c, u, v); }, c.shading);

  DslrShot shot;
  shot.camera = cam;
  // Every pixel of both maps is written below, so reused buffers need no clearing.
  radiance_.create(h, w, CV_32FC3);
  sigma_.create(h, w, CV_32FC1);
  if (options.truth) {
    shot.view_id.create(h, w, CV_8UC1);
    shot.object_id.create(h, w, CV_8UC1);
    shot.point.create(h, w, CV_32FC3);
    shot.normal.create(h, w, CV_32FC3);
    shot.sto2.create(h, w, CV_32FC1);
  }
  const OpticsBlur optics(dc, cam, options.aperture_f);

  // 2. Pixels, in strips of rows with a one-row halo for the footprint Jacobian (SampleRing). A strip traces
  // the even rows from y0 − 4 to y1 + 2 (the cubic's nodes for its first and last odd rows): four more than
  // its own, which 64-row strips spread thinly; 45 strips still balance 2–8 workers.
  constexpr int kStrip = 64;
  const int strips = (h + kStrip - 1) / kStrip;
  auto buffers = std::vector<std::vector<Sample>>(size_t(workerCount()));
  parallelItems(strips, [&](int st, int worker) {
    const int y0 = st * kStrip, y1 = std::min(h, y0 + kStrip);
    SampleRing ring(c, buffers[size_t(worker)], y0);
    for (int y = y0; y < y1; ++y) {
      ring.ensure(y + 1);
      shadeRow(c, ring, optics, y, &radiance_, &sigma_, options.truth ? &shot : nullptr);
    }
  });
  buffers.clear();

  // 3.+4. Blur and sensor, fused strip by strip: vignetting, exposure, noise, 12-bit raw, mosaic. Without a
  // mosaic the sensor stage writes the output encoding directly (no intermediate 16-bit RGB image: one pass
  // and ~70 MB of fresh pages less per shot); with one, the mosaic is demosaiced first.
  const VariableBlur blur(radiance_, sigma_);
  if (options.keep_radiance) shot.radiance.create(h, w, CV_32FC3);
  const SensorStage sensor(c, dc, options);
  shot.bit_depth = options.sixteen_bit ? 16 : 8;
  cv::Mat mosaic;
  if (dc.bayer)
    mosaic.create(h, w, CV_16UC1);
  else
    shot.image = outputImage(h, w, options.sixteen_bit ? CV_16UC3 : CV_8UC3);
  constexpr int kSensorStrip = 64;
  parallelItems((h + kSensorStrip - 1) / kSensorStrip, [&](int st, int) {
    const int y0 = st * kSensorStrip, y1 = std::min(h, y0 + kSensorStrip);
    cv::Mat blurred;
    blur.rows(y0, y1, &blurred);
    if (options.keep_radiance) blurred.copyTo(shot.radiance.rowRange(y0, y1));
    sensor.expose(blurred, y0, y1, &mosaic, &shot.image);
  });
  if (dc.bayer) {
    shot.raw = mosaic.clone();
    sensor.demosaic(mosaic, &shot.image, [&]() -> cv::Mat& { return outputImage(h, w, CV_8UC3); });
  }
  return shot;
}

}  // namespace mvhsi::sim
