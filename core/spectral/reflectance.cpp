// SPDX-License-Identifier: Apache-2.0
#include "core/spectral/reflectance.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>

namespace mvhsi::spectral {

std::string qualityFlagNames(uint8_t flags) {
  static constexpr std::pair<uint8_t, const char*> kNames[] = {
      {kQualitySaturated, "saturated"},      {kQualityWhiteTooDark, "white_too_dark"},
      {kQualityNonPositive, "non_positive"}, {kQualityNonFinite, "non_finite"},
      {kQualityFitInvalid, "fit_invalid"},   {kQualityOutsideView, "outside_view"},
  };
  std::string out;
  for (const auto& [bit, name] : kNames) {
    if (flags & bit) {
      if (!out.empty()) out += ',';
      out += name;
    }
  }
  return out;
}

cv::Mat ReflectanceResult::qualityOf(const std::vector<int>& bands) const {
  if (band_quality.empty()) return quality.clone();  // no per-band layers: every band's flags (conservative)
  cv::Mat q = cv::Mat::zeros(quality.size(), CV_8UC1);
  for (int b : bands) {
    if (b >= 0 && b < static_cast<int>(band_quality.size()))
      cv::bitwise_or(q, band_quality[static_cast<size_t>(b)], q);
  }
  return q;
}

namespace {

cv::Mat toFloat(const cv::Mat& m) {
  if (m.depth() == CV_32F) return m;
  cv::Mat f;
  m.convertTo(f, CV_32F);
  return f;
}

double saturationLevel(const SpectralCube& cube, const ReflectanceOptions& o) {
  if (cube.depth() == CV_16U) {
    const int bits = cube.provenance().bit_depth > 0 ? std::min(cube.provenance().bit_depth, 16) : 16;
    return (std::ldexp(1.0, bits) - 1.0) * o.saturation_fraction;
  }
  return o.float_saturation_counts > 0.0 ? o.float_saturation_counts : HUGE_VAL;
}

double valueAt(const cv::Mat& m, size_t i) {
  return m.depth() == CV_16U ? static_cast<double>(m.ptr<uint16_t>()[i])
                             : static_cast<double>(m.ptr<float>()[i]);
}

// Median of W − D over a strided subsample (~16k pixels): enough to tell a real white from a missing one.
double sampledMedianDifference(const cv::Mat& w, const cv::Mat* d) {
  std::vector<double> v;
  const size_t n = w.total();
  const size_t step = std::max<size_t>(1, n / 16384);
  v.reserve(n / step + 1);
  for (size_t i = 0; i < n; i += step) {
    const double x = valueAt(w, i) - (d ? valueAt(*d, i) : 0.0);
    if (std::isfinite(x)) v.push_back(x);
  }
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Row y of a CV_16U or CV_32F plane as floats (16-bit counts are exact in float).
const float* rowAsFloat(const cv::Mat& m, int y, std::vector<float>& buf) {
  if (m.depth() == CV_32F) return m.ptr<float>(y);
  buf.resize(static_cast<size_t>(m.cols));
  const uint16_t* p = m.ptr<uint16_t>(y);
  for (int x = 0; x < m.cols; ++x) buf[static_cast<size_t>(x)] = p[x];
  return buf.data();
}

struct BandParams {
  double k = 1.0, min_w = 0.0, lo = 0.0, hi = 0.0;
  float sat_i = 0.0f, sat_w = 0.0f;
};

// One row of one band, branch-free so it vectorises. Double arithmetic with one rounding to float at the end,
// so R is exact to float32 precision.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__) && \
    !defined(__SANITIZE_THREAD__)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void calibrateRow(const BandParams& p, const float* __restrict I, const float* __restrict W,
                  const float* __restrict DI, const float* __restrict DW, float* __restrict R,
                  uint8_t* __restrict q, int width) {
  const double k = p.k, min_w = p.min_w, lo = p.lo, hi = p.hi;
  const float sat_i = p.sat_i, sat_w = p.sat_w;
  for (int x = 0; x < width; ++x) {
    const double i = static_cast<double>(I[x]) - static_cast<double>(DI[x]);
    const double w = static_cast<double>(W[x]) - static_cast<double>(DW[x]);
    const bool finite = (std::abs(i) <= DBL_MAX) & (std::abs(w) <= DBL_MAX);
    int64_t f = finite ? 0 : kQualityNonFinite;
    f |= ((I[x] >= sat_i) | (W[x] >= sat_w)) ? kQualitySaturated : 0;
    f |= w >= min_w ? 0 : kQualityWhiteTooDark;
    const bool wpos = w > 0.0;
    double r = k * i / (wpos ? w : 1.0);
    r = wpos ? r : 0.0;
    f |= r > 0.0 ? 0 : kQualityNonPositive;
    r = r > lo ? r : lo;  // also maps NaN to lo
    r = r < hi ? r : hi;
    R[x] = static_cast<float>(r);
    q[x] = static_cast<uint8_t>(q[x] | f);
  }
}

// Counts per second per unit gain for a frame, or 1 when its exposure is unknown.
double countsScale(const Band& b) {
  return b.exposure_s > 0.0 ? 1.0 / (b.exposure_s * b.gain) : 1.0 / b.gain;
}

Status checkOptions(const SpectralCube& sample, const ReflectanceOptions& o) {
  if (!o.white_reflectance_per_band.empty() &&
      static_cast<int>(o.white_reflectance_per_band.size()) != sample.bandCount()) {
    return absl::InvalidArgumentError(
        fmt::format("reflectance: {} white reflectance values given for a {}-band cube",
                    o.white_reflectance_per_band.size(), sample.bandCount()));
  }
  for (size_t b = 0; b < o.white_reflectance_per_band.size(); ++b) {
    if (!(o.white_reflectance_per_band[b] > 0.0)) {
      return absl::InvalidArgumentError(
          fmt::format("reflectance: white reflectance of band {} must be > 0, got {}", b,
                      o.white_reflectance_per_band[b]));
    }
  }
  if (!(o.white_reflectance > 0.0)) {
    return absl::InvalidArgumentError(
        fmt::format("reflectance: white reflectance must be > 0, got {}", o.white_reflectance));
  }
  if (!(o.clip_min > 0.0 && o.clip_max > o.clip_min)) {
    return absl::InvalidArgumentError(
        fmt::format("reflectance: clip range [{}, {}] must satisfy 0 < min < max", o.clip_min, o.clip_max));
  }
  return OkStatus();
}

}  // namespace

StatusOr<ReflectanceResult> computeReflectance(const SpectralCube& sample, const CalibrationFrames& frames,
                                               const ReflectanceOptions& o) {
  if (sample.empty()) return absl::InvalidArgumentError("reflectance: empty sample cube");
  MVHSI_RETURN_IF_ERROR(checkOptions(sample, o));
  MVHSI_RETURN_IF_ERROR(checkCompatible(sample, frames.white, "white reference"));
  if (frames.dark) MVHSI_RETURN_IF_ERROR(checkCompatible(sample, *frames.dark, "dark frame"));
  if (frames.white_dark)
    MVHSI_RETURN_IF_ERROR(checkCompatible(sample, *frames.white_dark, "white dark frame"));

  ReflectanceResult result;
  const SpectralCube* white_dark =
      frames.white_dark ? &*frames.white_dark : (frames.dark ? &*frames.dark : nullptr);
  if (!frames.dark) result.notes.push_back("no dark frame: dark taken as zero counts");
  const double sat_sample = saturationLevel(sample, o);
  const double sat_white = saturationLevel(frames.white, o);
  const cv::Size size = sample.size();
  result.quality = cv::Mat::zeros(size, CV_8UC1);
  std::vector<cv::Mat> planes;
  std::vector<Band> bands = sample.bands();

  for (int b = 0; b < sample.bandCount(); ++b) {
    const Band& bs = sample.band(b);
    const Band& bw = frames.white.band(b);
    if ((bs.exposure_s > 0.0) != (bw.exposure_s > 0.0)) {
      result.notes.push_back(
          fmt::format("band {} ({} nm): exposure known for only one of sample/white; counts compared without "
                      "exposure scaling",
                      b, bs.wavelength_nm));
    }
    const bool scale_known = bs.exposure_s > 0.0 && bw.exposure_s > 0.0;
    const double s_sample = scale_known ? countsScale(bs) : 1.0 / bs.gain;
    const double s_white = scale_known ? countsScale(bw) : 1.0 / bw.gain;
    if (frames.dark && !frames.white_dark && scale_known &&
        std::abs(bs.exposure_s - bw.exposure_s) > 1e-3 * bs.exposure_s) {
      result.notes.push_back(
          fmt::format("band {} ({} nm): white ({} s) and sample ({} s) exposures differ but only one dark "
                      "frame was given; it "
                      "is used for both (valid when the dark is bias-dominated, as for a cooled CCD)",
                      b, bs.wavelength_nm, bw.exposure_s, bs.exposure_s));
    }
    if (frames.dark && !frames.white_dark && std::abs(bs.gain - bw.gain) > 1e-6 * bs.gain) {
      result.notes.push_back(fmt::format(
          "band {} ({} nm): white (gain {}) and sample (gain {}) were taken at different gains but only one "
          "dark "
          "frame was given; it is used for both (valid when the dark is the gain-independent bias)",
          b, bs.wavelength_nm, bw.gain, bs.gain));
    }
    const double rw = o.white_reflectance_per_band.empty()
                          ? o.white_reflectance
                          : o.white_reflectance_per_band[static_cast<size_t>(b)];
    const cv::Mat& I = sample.plane(b);
    const cv::Mat& W = frames.white.plane(b);
    const cv::Mat* DI = frames.dark ? &frames.dark->plane(b) : nullptr;
    const cv::Mat* DW = white_dark ? &white_dark->plane(b) : nullptr;

    // White signal first: a white that is not brighter than its dark is a failed reference, not a dark scene.
    const double median_w = sampledMedianDifference(W, DW);
    if (!(median_w >= o.min_white_signal_counts)) {
      return absl::FailedPreconditionError(fmt::format(
          "white reference band {} ({} nm): median white − dark is {:.1f} counts (needs ≥ {}): the white "
          "frame "
          "is zero, darker than the dark frame or not a white reference; retake the white reference with the "
          "light on and the Spectralon tile in place",
          b, bs.wavelength_nm, median_w, o.min_white_signal_counts));
    }

    BandParams p;
    p.k = rw * s_sample / s_white;
    p.min_w = o.min_white_signal_counts;
    p.lo = o.clip_min;
    p.hi = o.clip_max;
    p.sat_i = static_cast<float>(std::min(sat_sample, 3.0e38));
    p.sat_w = static_cast<float>(std::min(sat_white, 3.0e38));
    cv::Mat R(size, CV_32FC1);
    cv::Mat band_q = cv::Mat::zeros(size, CV_8UC1);
    cv::parallel_for_(
        cv::Range(0, size.height),
        [&](const cv::Range& rows) {
          std::vector<float> bi, bw, bdi, bdw;
          const std::vector<float> zeros(static_cast<size_t>(size.width), 0.0f);
          for (int y = rows.start; y < rows.end; ++y) {
            calibrateRow(p, rowAsFloat(I, y, bi), rowAsFloat(W, y, bw),
                         DI ? rowAsFloat(*DI, y, bdi) : zeros.data(),
                         DW ? rowAsFloat(*DW, y, bdw) : zeros.data(), R.ptr<float>(y), band_q.ptr<uint8_t>(y),
                         size.width);
          }
        },
        std::max(1.0, size.height / 16.0));
    cv::bitwise_or(result.quality, band_q, result.quality);
    result.band_quality.push_back(std::move(band_q));
    planes.push_back(std::move(R));
  }
  CubeProvenance prov = sample.provenance();
  MVHSI_ASSIGN_OR_RETURN(result.reflectance, SpectralCube::create(std::move(planes), std::move(bands), prov,
                                                                  CubeQuantity::Reflectance));
  return result;
}

StatusOr<ReflectanceResult> reflectanceFromCube(const SpectralCube& cube, const ReflectanceOptions& o) {
  if (cube.empty()) return absl::InvalidArgumentError("reflectance: empty cube");
  MVHSI_RETURN_IF_ERROR(checkOptions(cube, o));
  ReflectanceResult result;
  result.quality = cv::Mat::zeros(cube.size(), CV_8UC1);
  const float lo = static_cast<float>(o.clip_min), hi = static_cast<float>(o.clip_max);
  std::vector<cv::Mat> planes;
  for (int b = 0; b < cube.bandCount(); ++b) {
    cv::Mat R = cube.depth() == CV_32F ? cube.plane(b).clone() : toFloat(cube.plane(b));
    cv::Mat band_q = cv::Mat::zeros(cube.size(), CV_8UC1);
    for (int y = 0; y < R.rows; ++y) {
      float* pr = R.ptr<float>(y);
      uint8_t* q = band_q.ptr<uint8_t>(y);
      for (int x = 0; x < R.cols; ++x) {
        float r = pr[x];
        if (!std::isfinite(r)) {
          q[x] |= kQualityNonFinite;
          r = lo;
        } else if (!(r > 0.0f)) {
          q[x] |= kQualityNonPositive;
        }
        pr[x] = std::clamp(r, lo, hi);
      }
    }
    cv::bitwise_or(result.quality, band_q, result.quality);
    result.band_quality.push_back(std::move(band_q));
    planes.push_back(std::move(R));
  }
  MVHSI_ASSIGN_OR_RETURN(
      result.reflectance,
      SpectralCube::create(std::move(planes), cube.bands(), cube.provenance(), CubeQuantity::Reflectance));
  return result;
}

}  // namespace mvhsi::spectral
