// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/tissue_map.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/spectral/reflectance.h"

namespace mvhsi::oximetry {
namespace {

constexpr std::array<std::string_view, kMaskReasonCount> kNames = {
    "tissue", "no_data", "saturated", "dark", "no_haemoglobin", "specular", "poor_fit"};

constexpr uint8_t kNoDataFlags =
    spectral::kQualityWhiteTooDark | spectral::kQualityNonPositive | spectral::kQualityNonFinite;

// The per-pixel quantities the criteria test: mean and min/max reflectance over the fitted bands, THb and the
// residual (a failed fit counts as no haemoglobin, residual 1).
struct Criteria {
  cv::Mat mean, ratio, thb, residual;
};

Criteria criteriaOf(const OximetryMaps& maps, const std::vector<cv::Mat>& planes) {
  const cv::Size size = maps.sto2.size();
  Criteria c{cv::Mat(size, CV_32FC1), cv::Mat(size, CV_32FC1), cv::Mat(size, CV_32FC1),
             cv::Mat(size, CV_32FC1)};
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& range) {
    std::vector<const float*> rows(planes.size());
    for (int y = range.start; y < range.end; ++y) {
      for (size_t k = 0; k < planes.size(); ++k) rows[k] = planes[k].ptr<float>(y);
      const float* thb = maps.thb.ptr<float>(y);
      const float* res = maps.residual.ptr<float>(y);
      float* mean = c.mean.ptr<float>(y);
      float* ratio = c.ratio.ptr<float>(y);
      float* t = c.thb.ptr<float>(y);
      float* r = c.residual.ptr<float>(y);
      for (int x = 0; x < size.width; ++x) {
        float sum = 0.0f, lo = rows[0][x], hi = rows[0][x];
        for (const float* row : rows) {
          sum += row[x];
          lo = std::min(lo, row[x]);
          hi = std::max(hi, row[x]);
        }
        const bool finite = std::isfinite(sum);
        mean[x] = finite ? sum / static_cast<float>(rows.size()) : 0.0f;
        ratio[x] = finite && hi > 0.0f ? lo / hi : 1.0f;
        t[x] = std::isfinite(thb[x]) ? thb[x] : 0.0f;
        r[x] = std::isfinite(res[x]) ? res[x] : 1.0f;
      }
    }
  });
  return c;
}

MaskReason reasonOf(uint8_t quality, float mean, float ratio, float thb, float residual,
                    const TissueMaskOptions& o) {
  if (quality & kNoDataFlags) return MaskReason::kNoData;
  if (quality & spectral::kQualitySaturated) return MaskReason::kSaturated;
  if (!(mean >= o.min_reflectance)) return MaskReason::kDark;
  if ((quality & spectral::kQualityFitInvalid) || !(thb >= o.min_thb_uM_cm))
    return MaskReason::kNoHaemoglobin;
  // Flat with a haemoglobin fit: bright is a highlight on tissue (the second differences cancel its offset,
  // so THb survives), dim is a grey surface whose noise fitted some haemoglobin.
  if (ratio >= o.flat_ratio)
    return mean >= o.specular_min_reflectance ? MaskReason::kSpecular : MaskReason::kNoHaemoglobin;
  if (!(residual <= o.max_residual)) return MaskReason::kPoorFit;
  return MaskReason::kTissue;
}

}  // namespace

std::string_view maskReasonName(MaskReason reason) {
  const auto i = static_cast<size_t>(reason);
  return i < kNames.size() ? kNames[i] : "unknown";
}

std::string maskReasonLegend() {
  std::string s;
  for (size_t i = 0; i < kNames.size(); ++i) s += fmt::format("{}{} {}", i ? ", " : "", i, kNames[i]);
  return s;
}

cv::Mat tissueMask(const OximetryMaps& maps, const spectral::SpectralCube& reflectance,
                   const std::vector<int>& bands, const TissueMaskOptions& options) {
  CV_Assert(!bands.empty() && maps.sto2.type() == CV_32FC1);
  std::vector<cv::Mat> planes;
  for (int b : bands) {
    cv::Mat p = reflectance.plane(b);
    if (p.type() != CV_32FC1) p.convertTo(p, CV_32F);
    CV_Assert(p.size() == maps.sto2.size());
    planes.push_back(p);
  }
  Criteria c = criteriaOf(maps, planes);
  if (options.window_px > 1) {
    const cv::Size k(options.window_px, options.window_px);
    for (cv::Mat* m : {&c.mean, &c.ratio, &c.thb, &c.residual})
      cv::blur(*m, *m, k, {-1, -1}, cv::BORDER_REPLICATE);
  }
  cv::Mat mask(maps.sto2.size(), CV_8UC1);
  cv::parallel_for_(cv::Range(0, mask.rows), [&](const cv::Range& range) {
    for (int y = range.start; y < range.end; ++y) {
      const uint8_t* q = maps.quality.ptr<uint8_t>(y);
      const float *mean = c.mean.ptr<float>(y), *ratio = c.ratio.ptr<float>(y);
      const float *thb = c.thb.ptr<float>(y), *res = c.residual.ptr<float>(y);
      uint8_t* m = mask.ptr<uint8_t>(y);
      for (int x = 0; x < mask.cols; ++x) {
        m[x] = static_cast<uint8_t>(reasonOf(q[x], mean[x], ratio[x], thb[x], res[x], options));
      }
    }
  });
  return mask;
}

std::vector<std::pair<std::string, long long>> maskCounts(const cv::Mat& mask) {
  std::array<long long, 256> counts{};
  for (int y = 0; y < mask.rows; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) ++counts[m[x]];
  }
  std::vector<std::pair<std::string, long long>> out;
  for (int i = 0; i < kMaskReasonCount; ++i)
    out.emplace_back(std::string(kNames[static_cast<size_t>(i)]), counts[static_cast<size_t>(i)]);
  return out;
}

cv::Mat regulariseSto2(const cv::Mat& sto2, const cv::Mat& mask, double sigma_px) {
  CV_Assert(sto2.type() == CV_32FC1 && mask.type() == CV_8UC1 && mask.size() == sto2.size());
  cv::Mat weight(sto2.size(), CV_32FC1), weighted(sto2.size(), CV_32FC1);
  for (int y = 0; y < sto2.rows; ++y) {
    const float* s = sto2.ptr<float>(y);
    const uint8_t* m = mask.ptr<uint8_t>(y);
    float* w = weight.ptr<float>(y);
    float* sw = weighted.ptr<float>(y);
    for (int x = 0; x < sto2.cols; ++x) {
      const bool on = m[x] == static_cast<uint8_t>(MaskReason::kTissue) && std::isfinite(s[x]);
      w[x] = on ? 1.0f : 0.0f;
      sw[x] = on ? s[x] : 0.0f;
    }
  }
  if (sigma_px > 0.0) {
    // ±3σ holds 99.7 % of the kernel; zero outside the image so the edge normalises like the mask.
    const int half = std::max(1, static_cast<int>(std::ceil(3.0 * sigma_px)));
    const cv::Mat k = cv::getGaussianKernel(2 * half + 1, sigma_px, CV_32F);
    cv::sepFilter2D(weighted, weighted, CV_32F, k, k, cv::Point(-1, -1), 0.0, cv::BORDER_CONSTANT);
    cv::sepFilter2D(weight, weight, CV_32F, k, k, cv::Point(-1, -1), 0.0, cv::BORDER_CONSTANT);
  }
  cv::Mat out(sto2.size(), CV_32FC1);
  for (int y = 0; y < sto2.rows; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    const float* w = weight.ptr<float>(y);
    const float* sw = weighted.ptr<float>(y);
    const float* s = sto2.ptr<float>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < sto2.cols; ++x) {
      const bool on = m[x] == static_cast<uint8_t>(MaskReason::kTissue) && std::isfinite(s[x]);
      o[x] = on && w[x] > 0.0f ? sw[x] / w[x] : std::numeric_limits<float>::quiet_NaN();
    }
  }
  return out;
}

}  // namespace mvhsi::oximetry
