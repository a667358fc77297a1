// SPDX-License-Identifier: Apache-2.0
#include "core/spectral/reflectance.h"

#include <algorithm>
#include <cmath>

namespace mvhsi::spectral {

std::string qualityFlagNames(uint8_t flags) {
  static constexpr std::pair<uint8_t, const char*> kNames[] = {
      {kQualitySaturated, "saturated"},       {kQualityWhiteTooDark, "white_too_dark"},
      {kQualityNonPositive, "non_positive"},  {kQualityNonFinite, "non_finite"},
      {kQualityFitInvalid, "fit_invalid"},    {kQualityOutsideView, "outside_view"},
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

// Median of a strided subsample (≥ ~10k pixels): enough to tell a real white from a missing one.
double sampledMedian(const cv::Mat& f) {
  std::vector<float> v;
  const size_t n = f.total();
  const size_t step = std::max<size_t>(1, n / 16384);
  v.reserve(n / step + 1);
  const float* p = f.ptr<float>();
  for (size_t i = 0; i < n; i += step) {
    if (std::isfinite(p[i])) v.push_back(p[i]);
  }
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Counts per second per unit gain for a frame, or 1 when its exposure is unknown.
double countsScale(const Band& b) { return b.exposure_s > 0.0 ? 1.0 / (b.exposure_s * b.gain) : 1.0 / b.gain; }

Status checkOptions(const SpectralCube& sample, const ReflectanceOptions& o) {
  if (!o.white_reflectance_per_band.empty() &&
      static_cast<int>(o.white_reflectance_per_band.size()) != sample.bandCount()) {
    return absl::InvalidArgumentError(
        fmt::format("reflectance: {} white reflectance values given for a {}-band cube",
                    o.white_reflectance_per_band.size(), sample.bandCount()));
  }
  for (size_t b = 0; b < o.white_reflectance_per_band.size(); ++b) {
    if (!(o.white_reflectance_per_band[b] > 0.0)) {
      return absl::InvalidArgumentError(fmt::format("reflectance: white reflectance of band {} must be > 0, got {}",
                                                    b, o.white_reflectance_per_band[b]));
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
  if (frames.white_dark) MVHSI_RETURN_IF_ERROR(checkCompatible(sample, *frames.white_dark, "white dark frame"));

  ReflectanceResult result;
  const SpectralCube* white_dark = frames.white_dark ? &*frames.white_dark : (frames.dark ? &*frames.dark : nullptr);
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
      result.notes.push_back(fmt::format(
          "band {} ({} nm): exposure known for only one of sample/white; counts compared without exposure scaling",
          b, bs.wavelength_nm));
    }
    const bool scale_known = bs.exposure_s > 0.0 && bw.exposure_s > 0.0;
    const double s_sample = scale_known ? countsScale(bs) : 1.0 / bs.gain;
    const double s_white = scale_known ? countsScale(bw) : 1.0 / bw.gain;
    if (frames.dark && !frames.white_dark && scale_known && std::abs(bs.exposure_s - bw.exposure_s) > 1e-3 * bs.exposure_s) {
      result.notes.push_back(fmt::format(
          "band {} ({} nm): white ({} s) and sample ({} s) exposures differ but only one dark frame was given; it "
          "is used for both (valid when the dark is bias-dominated, as for a cooled CCD)",
          b, bs.wavelength_nm, bw.exposure_s, bs.exposure_s));
    }
    const double rw = o.white_reflectance_per_band.empty() ? o.white_reflectance
                                                           : o.white_reflectance_per_band[static_cast<size_t>(b)];
    const cv::Mat I = toFloat(sample.plane(b));
    const cv::Mat W = toFloat(frames.white.plane(b));
    cv::Mat DI = frames.dark ? toFloat(frames.dark->plane(b)) : cv::Mat();
    cv::Mat DW = white_dark ? toFloat(white_dark->plane(b)) : cv::Mat();

    // White signal first: a white that is not brighter than its dark is a failed reference, not a dark scene.
    cv::Mat wsig = DW.empty() ? W.clone() : cv::Mat(W - DW);
    const double median_w = sampledMedian(wsig);
    if (!(median_w >= o.min_white_signal_counts)) {
      return absl::FailedPreconditionError(fmt::format(
          "white reference band {} ({} nm): median white − dark is {:.1f} counts (needs ≥ {}): the white frame "
          "is zero, darker than the dark frame or not a white reference; retake the white reference with the "
          "light on and the Spectralon tile in place",
          b, bs.wavelength_nm, median_w, o.min_white_signal_counts));
    }

    // Double arithmetic with one rounding to float at the end: R is exact to float32 precision.
    const double k = rw * s_sample / s_white;
    const double min_w = o.min_white_signal_counts;
    const double lo = o.clip_min, hi = o.clip_max;
    cv::Mat R(size, CV_32FC1);
    for (int y = 0; y < size.height; ++y) {
      const float* pi = I.ptr<float>(y);
      const float* pw = W.ptr<float>(y);
      const float* pdi = DI.empty() ? nullptr : DI.ptr<float>(y);
      const float* pdw = DW.empty() ? nullptr : DW.ptr<float>(y);
      float* pr = R.ptr<float>(y);
      uint8_t* q = result.quality.ptr<uint8_t>(y);
      for (int x = 0; x < size.width; ++x) {
        uint8_t flags = 0;
        const double i = static_cast<double>(pi[x]) - (pdi ? pdi[x] : 0.0);
        const double w = static_cast<double>(pw[x]) - (pdw ? pdw[x] : 0.0);
        if (!std::isfinite(i) || !std::isfinite(w)) flags |= kQualityNonFinite;
        if (pi[x] >= sat_sample || pw[x] >= sat_white) flags |= kQualitySaturated;
        if (!(w >= min_w)) flags |= kQualityWhiteTooDark;
        double r = (w > 0.0) ? k * i / w : 0.0;
        if (!(r > 0.0)) flags |= kQualityNonPositive;
        if (!std::isfinite(r)) r = lo;
        pr[x] = static_cast<float>(std::clamp(r, lo, hi));
        q[x] |= flags;
      }
    }
    planes.push_back(std::move(R));
  }
  CubeProvenance prov = sample.provenance();
  MVHSI_ASSIGN_OR_RETURN(result.reflectance,
                         SpectralCube::create(std::move(planes), std::move(bands), prov, CubeQuantity::Reflectance));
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
    for (int y = 0; y < R.rows; ++y) {
      float* pr = R.ptr<float>(y);
      uint8_t* q = result.quality.ptr<uint8_t>(y);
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
    planes.push_back(std::move(R));
  }
  MVHSI_ASSIGN_OR_RETURN(result.reflectance, SpectralCube::create(std::move(planes), cube.bands(), cube.provenance(),
                                                                  CubeQuantity::Reflectance));
  return result;
}

}  // namespace mvhsi::spectral
