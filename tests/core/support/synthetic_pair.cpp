// SPDX-License-Identifier: Apache-2.0
#include "tests/core/support/synthetic_pair.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <opencv2/core.hpp>
#include <random>

namespace mvhsi::stereo {
namespace {

constexpr int kMargin = 128;  // texture columns beyond each side of the image (right views look past it)
constexpr int kLanczosA = 8;  // 16 taps
constexpr double kF0 = 0.02;  // cycles/px: keeps the 1/f spectrum finite at low frequencies

// Band-limited noise, zero mean and unit variance, periodic in both directions.
cv::Mat noiseField(int rows, int cols, double max_frequency, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  cv::Mat spec(rows, cols, CV_32FC2);
  for (int v = 0; v < rows; ++v) {
    const double fy = (v <= rows / 2 ? v : v - rows) / static_cast<double>(rows);
    for (int u = 0; u < cols; ++u) {
      const double fx = (u <= cols / 2 ? u : u - cols) / static_cast<double>(cols);
      const double f = std::hypot(fx, fy);
      const float re = normal(rng), im = normal(rng);
      const double amp = (f == 0.0 || f > max_frequency) ? 0.0 : 1.0 / (f + kF0);
      spec.at<cv::Vec2f>(v, u) = cv::Vec2f(static_cast<float>(re * amp), static_cast<float>(im * amp));
    }
  }
  cv::Mat field;
  cv::dft(spec, field, cv::DFT_INVERSE | cv::DFT_SCALE | cv::DFT_REAL_OUTPUT);
  cv::Mat f64;
  field.convertTo(f64, CV_64F);
  cv::Scalar mean, sd;
  cv::meanStdDev(f64, mean, sd);
  f64 = (f64 - mean[0]) / (sd[0] > 0 ? sd[0] : 1.0);
  return f64;
}

double lanczos(double s) {
  if (s == 0.0) return 1.0;
  if (std::abs(s) >= kLanczosA) return 0.0;
  const double ps = std::numbers::pi * s;
  return kLanczosA * std::sin(ps) * std::sin(ps / kLanczosA) / (ps * ps);
}

struct Texture {
  cv::Mat field;  // CV_64F, kMargin columns of offset
  double mean = 0, amplitude = 0, stripe_period = 0;

  double at(double x, int y) const {
    if (amplitude == 0.0) return mean;
    if (stripe_period > 0)
      return mean + amplitude * std::numbers::sqrt2 * std::sin(2 * std::numbers::pi * x / stripe_period);
    const int cols = field.cols;
    const double u = x + kMargin;
    const double* row = field.ptr<double>(y);
    const auto wrap = [cols](long k) { return static_cast<int>(((k % cols) + cols) % cols); };
    const double fl = std::floor(u);
    if (u == fl) return mean + amplitude * row[wrap(static_cast<long>(fl))];
    double sum = 0, wsum = 0;
    for (long k = static_cast<long>(fl) - kLanczosA + 1; k <= static_cast<long>(fl) + kLanczosA; ++k) {
      const double w = lanczos(u - static_cast<double>(k));
      sum += w * row[wrap(k)];
      wsum += w;
    }
    return mean + amplitude * sum / wsum;
  }
};

// Left-image x of the point of `s` seen at right column xr: x = xr + d(x, y), a contraction when |∂d/∂x| < 1.
double solveLeftX(const SyntheticSurface& s, double xr, double y) {
  double x = xr + s.disparity(xr, y);
  for (int it = 0; it < 200; ++it) {
    const double next = xr + s.disparity(x, y);
    if (std::abs(next - x) < 1e-10) return next;
    x = next;
  }
  return x;
}

bool covers(const SyntheticSurface& s, double x, double y) { return !s.covers || s.covers(x, y); }

}  // namespace

StatusOr<SyntheticPair> renderSyntheticPair(const std::vector<SyntheticSurface>& surfaces,
                                            const SyntheticSensor& sensor) {
  if (surfaces.empty()) return absl::InvalidArgumentError("synthetic pair: the scene has no surfaces");
  for (const auto& s : surfaces) {
    if (!s.disparity)
      return absl::InvalidArgumentError("synthetic pair: a surface has no disparity function");
  }
  if (sensor.size.width < 8 || sensor.size.height < 8) {
    return absl::InvalidArgumentError(
        fmt::format("synthetic pair: size {}x{} is too small", sensor.size.width, sensor.size.height));
  }
  if (sensor.depth != CV_8U && sensor.depth != CV_16U && sensor.depth != CV_32F) {
    return absl::InvalidArgumentError("synthetic pair: depth must be CV_8U, CV_16U or CV_32F");
  }
  if (!(sensor.max_frequency > 0 && sensor.max_frequency <= 0.5)) {
    return absl::InvalidArgumentError(fmt::format(
        "synthetic pair: max_frequency must be in (0, 0.5] cycles/px, got {}", sensor.max_frequency));
  }
  const int W = sensor.size.width, H = sensor.size.height;
  const int tex_cols = cv::getOptimalDFTSize(W + 2 * kMargin);
  const int tex_rows = cv::getOptimalDFTSize(H);

  std::vector<Texture> tex(surfaces.size());
  for (std::size_t i = 0; i < surfaces.size(); ++i) {
    const auto& s = surfaces[i];
    tex[i].mean = sensor.texture_mean;
    tex[i].amplitude = sensor.texture_std * s.contrast;
    tex[i].stripe_period = s.stripe_period_px;
    if (tex[i].amplitude != 0.0 && s.stripe_period_px <= 0) {
      tex[i].field = noiseField(tex_rows, tex_cols, sensor.max_frequency, s.texture_seed);
    }
  }

  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  cv::Mat left(H, W, CV_64F), right(H, W, CV_64F);
  SyntheticPair out;
  out.disparity.create(H, W, CV_32F);
  out.occluded.create(H, W, CV_8U);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    std::vector<double> xs(surfaces.size());
    for (int y = rows.start; y < rows.end; ++y) {
      for (int x = 0; x < W; ++x) {
        // Left view: the nearest surface covering the pixel.
        int k = -1;
        double dk = -std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < surfaces.size(); ++i) {
          if (!covers(surfaces[i], x, y)) continue;
          const double d = surfaces[i].disparity(x, y);
          if (d > dk) dk = d, k = static_cast<int>(i);
        }
        left.at<double>(y, x) = k >= 0 ? tex[k].at(x, y) : sensor.texture_mean;
        out.disparity.at<float>(y, x) = k >= 0 ? static_cast<float>(dk) : static_cast<float>(kNaN);
        bool occ = k < 0;
        if (k >= 0) {
          const double xr = x - dk;
          occ = xr < 0 || xr > W - 1;
          for (std::size_t i = 0; i < surfaces.size() && !occ; ++i) {
            if (static_cast<int>(i) == k) continue;
            const double xi = solveLeftX(surfaces[i], xr, y);
            occ = covers(surfaces[i], xi, y) && surfaces[i].disparity(xi, y) > dk + 1e-9;
          }
        }
        out.occluded.at<std::uint8_t>(y, x) = occ ? 255 : 0;

        // Right view: every surface's point on this ray; the largest disparity is the nearest.
        int m = -1;
        double dm = -std::numeric_limits<double>::infinity(), xm = 0;
        for (std::size_t i = 0; i < surfaces.size(); ++i) {
          const double xi = solveLeftX(surfaces[i], x, y);
          if (!covers(surfaces[i], xi, y)) continue;
          const double d = surfaces[i].disparity(xi, y);
          if (d > dm) dm = d, m = static_cast<int>(i), xm = xi;
        }
        right.at<double>(y, x) = m >= 0 ? tex[m].at(xm, y) : sensor.texture_mean;
      }
    }
  });

  // Sensor: photometric change of the right camera, shot + read noise, quantisation.
  std::mt19937_64 rng(sensor.noise_seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto expose = [&](const cv::Mat& radiance, double gain, double offset) {
    cv::Mat img(H, W, sensor.depth);
    for (int y = 0; y < H; ++y) {
      for (int x = 0; x < W; ++x) {
        const double v = gain * radiance.at<double>(y, x) + offset;
        const double var =
            sensor.read_noise * sensor.read_noise +
            (sensor.electrons_per_level > 0 ? std::max(v, 0.0) / sensor.electrons_per_level : 0.0);
        const double s = v + std::sqrt(var) * normal(rng);
        switch (sensor.depth) {
          case CV_8U:
            img.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(s);
            break;
          case CV_16U:
            img.at<std::uint16_t>(y, x) = cv::saturate_cast<std::uint16_t>(s);
            break;
          default:
            img.at<float>(y, x) = static_cast<float>(s);
            break;
        }
      }
    }
    return img;
  };
  out.left = expose(left, 1.0, 0.0);
  out.right = expose(right, sensor.right_gain, sensor.right_offset);
  return out;
}

std::vector<SyntheticSurface> planeScene(double d0, double gx, double gy, std::uint64_t seed) {
  SyntheticSurface s;
  s.disparity = [=](double x, double y) { return d0 + gx * x + gy * y; };
  s.texture_seed = seed;
  return {s};
}

std::vector<SyntheticSurface> sinusoidScene(double d0, double amplitude, double period_px,
                                            std::uint64_t seed) {
  SyntheticSurface s;
  const double k = 2 * std::numbers::pi / period_px;
  s.disparity = [=](double x, double y) { return d0 + amplitude * std::sin(k * x) * std::cos(k * y); };
  s.texture_seed = seed;
  return {s};
}

std::vector<SyntheticSurface> stepScene(double d_back, double d_front, cv::Rect2d front, std::uint64_t seed) {
  SyntheticSurface back, fg;
  back.disparity = [=](double, double) { return d_back; };
  back.texture_seed = seed;
  fg.disparity = [=](double, double) { return d_front; };
  fg.covers = [=](double x, double y) {
    return x >= front.x && x < front.x + front.width && y >= front.y && y < front.y + front.height;
  };
  fg.texture_seed = seed + 1;
  return {back, fg};
}

}  // namespace mvhsi::stereo
