// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the stereo tests: rendering with checks, evaluation masks, noise-limited precision.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/stereo/stereo_matcher.h"
#include "tests/core/support/disparity_metrics.h"
#include "tests/core/support/synthetic_pair.h"

namespace mvhsi::stereo::testing {

// The small synthetic sensor most stereo unit tests use (320×240, the sensor's other defaults).
inline SyntheticSensor smallSensor() {
  SyntheticSensor s;
  s.size = {320, 240};
  return s;
}

inline SyntheticPair render(const std::vector<SyntheticSurface>& scene, const SyntheticSensor& sensor) {
  auto pair = renderSyntheticPair(scene, sensor);
  EXPECT_TRUE(pair.ok()) << pair.status();
  return pair.ok() ? *std::move(pair) : SyntheticPair{};
}

inline DisparityMap matchOrDie(StereoMatcher& m, const cv::Mat& l, const cv::Mat& r, const MatchParams& p) {
  auto out = m.match(l, r, p);
  EXPECT_TRUE(out.ok()) << out.status();
  return out.ok() ? *std::move(out) : DisparityMap{};
}

// Pixels any window matcher can be asked about: both windows inside the image, visible in the right view,
// the true disparity strictly inside the search range, and at least `margin` px (rows and columns) from any
// depth discontinuity of the truth (a window straddling one mixes two surfaces).
inline cv::Mat interiorMask(const SyntheticPair& pair, const MatchParams& p, int margin = 0) {
  const int r = p.window / 2;
  const int W = pair.disparity.cols, H = pair.disparity.rows;
  cv::Mat mask(pair.disparity.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < H; ++y) {
    for (int x = r; x < W - r; ++x) {
      const float d = pair.disparity.at<float>(y, x);
      if (!std::isfinite(d) || pair.occluded.at<std::uint8_t>(y, x)) continue;
      const double xr = x - d;
      if (xr < r + 1 || xr > W - r - 2) continue;
      if (d <= p.min_disparity + 1 || d >= p.min_disparity + p.num_disparities - 2) continue;
      mask.at<std::uint8_t>(y, x) = 255;
    }
  }
  if (margin > 0) {
    // Remove pixels near a jump in the truth (> 1 px between neighbours) or near an occlusion.
    cv::Mat edge(pair.disparity.size(), CV_8U, cv::Scalar(0));
    for (int y = 0; y < H; ++y) {
      for (int x = 0; x < W; ++x) {
        const float d = pair.disparity.at<float>(y, x);
        bool e = pair.occluded.at<std::uint8_t>(y, x) != 0;
        if (x + 1 < W) e = e || std::abs(pair.disparity.at<float>(y, x + 1) - d) > 1.0f;
        if (y + 1 < H) e = e || std::abs(pair.disparity.at<float>(y + 1, x) - d) > 1.0f;
        if (e) edge.at<std::uint8_t>(y, x) = 255;
      }
    }
    for (int y = 0; y < H; ++y) {
      for (int x = 0; x < W; ++x) {
        if (!edge.at<std::uint8_t>(y, x)) continue;
        cv::rectangle(mask, cv::Point(x - margin, y - margin), cv::Point(x + margin, y + margin),
                      cv::Scalar(0), cv::FILLED);
      }
    }
  }
  return mask;
}

inline DisparityErrorStats stats(const DisparityMap& m, const SyntheticPair& pair, const cv::Mat& mask) {
  auto s = compareDisparity(m.disparity, pair.disparity, mask);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? *s : DisparityErrorStats{};
}

// Noise-limited precision of a window matcher (Cramér–Rao for a shift estimated from N pixels with
// independent noise σ_n in both images): σ_d = √2·σ_n / (√N · g_rms), g_rms the rms horizontal gradient
// of the noise-free texture. g_rms is measured on the left image (central differences), removing the
// noise's own contribution (σ_n²/2 for a central difference).
inline double noiseLimitedPrecisionPx(const cv::Mat& left, double sigma_n, int window) {
  cv::Mat f;
  left.convertTo(f, CV_64F);
  double g2 = 0;
  std::size_t n = 0;
  for (int y = 0; y < f.rows; ++y) {
    for (int x = 1; x + 1 < f.cols; ++x, ++n) {
      const double g = 0.5 * (f.at<double>(y, x + 1) - f.at<double>(y, x - 1));
      g2 += g * g;
    }
  }
  const double g_rms = std::sqrt(std::max(1e-12, g2 / n - 0.5 * sigma_n * sigma_n));
  return std::sqrt(2.0) * sigma_n / (window * g_rms);
}

// First-order model of any window matcher on a non-fronto-parallel surface (the Lucas–Kanade
// linearisation): the estimate is the mean of the true disparities in the window weighted by the left
// image's horizontal gradient energy, so its error is that weighted mean minus the centre's disparity.
// Returns the RMS of this model error over `mask` — the part of the error that comes from the surface's
// slope and curvature, independent of how the matcher is implemented.
inline double windowModelErrorRms(const SyntheticPair& pair, int window, const cv::Mat& mask) {
  cv::Mat f;
  pair.left.convertTo(f, CV_64F);
  const int r = window / 2;
  double sum2 = 0;
  std::size_t n = 0;
  for (int y = r; y < f.rows - r; ++y) {
    for (int x = r + 1; x < f.cols - r - 1; ++x) {
      if (!mask.at<std::uint8_t>(y, x)) continue;
      double w = 0, wd = 0;
      for (int dy = -r; dy <= r; ++dy) {
        for (int dx = -r; dx <= r; ++dx) {
          const double g = 0.5 * (f.at<double>(y + dy, x + dx + 1) - f.at<double>(y + dy, x + dx - 1));
          const double t = pair.disparity.at<float>(y + dy, x + dx);
          if (!std::isfinite(t)) continue;
          w += g * g;
          wd += g * g * t;
        }
      }
      if (w <= 0) continue;
      const double e = wd / w - pair.disparity.at<float>(y, x);
      sum2 += e * e;
      ++n;
    }
  }
  return n ? std::sqrt(sum2 / n) : 0.0;
}

// Sensor noise of SyntheticSensor at its mean level, with 8-bit quantisation (1/12 level²).
inline double sensorSigma(const SyntheticSensor& s) {
  double v =
      s.read_noise * s.read_noise + (s.electrons_per_level > 0 ? s.texture_mean / s.electrons_per_level : 0);
  if (s.depth != CV_32F) v += 1.0 / 12.0;
  return std::sqrt(v);
}

}  // namespace mvhsi::stereo::testing
