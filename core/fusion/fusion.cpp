// SPDX-License-Identifier: Apache-2.0
#include "core/fusion/fusion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "core/base/atomic_file.h"
#include "core/oximetry/render.h"
#include "core/spectral/reflectance.h"

namespace mvhsi::fusion {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

cv::Point2d applyH(const cv::Matx33d& H, const cv::Point2d& p) {
  const cv::Vec3d q = H * cv::Vec3d(p.x, p.y, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

// The pixels a bilinear sample at (x, y) interpolates from: those of the 2×2 neighbourhood with a non-zero
// weight (one pixel at a pixel centre, two on a pixel row or column). Coordinates are clamped into the image,
// so the half-pixel border repeats the edge pixel and the weights always sum to 1.
struct Footprint {
  int n = 0;
  int x[4] = {}, y[4] = {};
  double w[4] = {};
};

Footprint bilinearFootprint(double x, double y, int width, int height) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  Footprint f;
  for (int dy = 0; dy <= 1; ++dy) {
    for (int dx = 0; dx <= 1; ++dx) {
      const double w = (dx ? fx : 1.0 - fx) * (dy ? fy : 1.0 - fy);
      if (!(w > 0.0)) continue;
      f.x[f.n] = std::clamp(x0 + dx, 0, width - 1);
      f.y[f.n] = std::clamp(y0 + dy, 0, height - 1);
      f.w[f.n] = w;
      ++f.n;
    }
  }
  return f;
}

float interpolate(const cv::Mat& m, const Footprint& f) {
  double sum = 0.0;
  for (int k = 0; k < f.n; ++k) sum += f.w[k] * m.at<float>(f.y[k], f.x[k]);
  return static_cast<float>(sum);
}

}  // namespace

StatusOr<PointOximetry> sampleAtPoints(const std::vector<cv::Vec3f>& points, const calib::CameraModel& cam,
                                       const registration::Registration& reg,
                                       const oximetry::OximetryMaps& maps) {
  if (maps.sto2.empty() || maps.thb.size() != maps.sto2.size() || maps.residual.size() != maps.sto2.size() ||
      maps.quality.size() != maps.sto2.size()) {
    return absl::InvalidArgumentError("fusion: oximetry maps are empty or of different sizes");
  }
  const cv::Matx33d Hinv = reg.moving_to_fixed.inv();
  PointOximetry out;
  const size_t n = points.size();
  out.sto2.assign(n, kNaN);
  out.thb.assign(n, kNaN);
  out.residual.assign(n, kNaN);
  out.quality.assign(n, static_cast<float>(spectral::kQualityOutsideView));
  out.ccd_px.assign(n, cv::Point2f(kNaN, kNaN));
  std::vector<cv::Point3d> front;
  std::vector<size_t> index;
  for (size_t i = 0; i < n; ++i) {
    const cv::Vec3f& p = points[i];
    if (std::isfinite(p[0]) && std::isfinite(p[1]) && p[2] > 0.0f) {
      front.emplace_back(p[0], p[1], p[2]);
      index.push_back(i);
    }
  }
  const std::vector<cv::Point2d> px = cam.project(front);
  const int W = maps.sto2.cols, H = maps.sto2.rows;
  for (size_t k = 0; k < index.size(); ++k) {
    const size_t i = index[k];
    const cv::Point2d c = applyH(Hinv, px[k]);
    out.ccd_px[i] = cv::Point2f(static_cast<float>(c.x), static_cast<float>(c.y));
    if (!(c.x > -0.5 && c.y > -0.5 && c.x < W - 0.5 && c.y < H - 0.5)) continue;
    // Quality and values from the same pixels: the flags of every pixel the value would interpolate from, and
    // a value only when none of them is flagged (a StO2 pixel that is NaN without a flag counts as
    // non_finite). So quality == 0 exactly where sto2 is finite, as in the maps.
    const Footprint f = bilinearFootprint(c.x, c.y, W, H);
    uint8_t q = 0;
    for (int k = 0; k < f.n; ++k) {
      const uint8_t pq = maps.quality.at<uint8_t>(f.y[k], f.x[k]);
      q |= pq;
      if (pq == 0 && !std::isfinite(maps.sto2.at<float>(f.y[k], f.x[k]))) q |= spectral::kQualityNonFinite;
    }
    out.quality[i] = static_cast<float>(q);
    if (q != 0) continue;
    out.sto2[i] = interpolate(maps.sto2, f);
    out.thb[i] = interpolate(maps.thb, f);
    out.residual[i] = interpolate(maps.residual, f);
    ++out.valid;
  }
  return out;
}

Status attachToPly(io::PlyData& ply, const PointOximetry& v) {
  if (v.sto2.size() != ply.vertexCount()) {
    return absl::InvalidArgumentError(fmt::format("fusion: {} oximetry values for a PLY with {} vertices",
                                                  v.sto2.size(), ply.vertexCount()));
  }
  MVHSI_RETURN_IF_ERROR(ply.setProperty("sto2", v.sto2));
  MVHSI_RETURN_IF_ERROR(ply.setProperty("thb", v.thb));
  MVHSI_RETURN_IF_ERROR(ply.setProperty("residual", v.residual));
  MVHSI_RETURN_IF_ERROR(ply.setProperty("quality", v.quality));
  return OkStatus();
}

io::PlyData colourMapped(const io::PlyData& ply, const PointOximetry& v) {
  io::PlyData out = ply;
  out.colors.resize(out.vertexCount());
  for (size_t i = 0; i < out.vertexCount() && i < v.sto2.size(); ++i)
    out.colors[i] = oximetry::sto2Colour(v.sto2[i]);
  out.comments.push_back(
      "vertex colours: StO2 on viridis, dark violet 0 % to yellow 100 %, grey = no value (masked)");
  return out;
}

oximetry::OximetryMaps mapsInCentreView(const oximetry::OximetryMaps& maps,
                                        const registration::Registration& reg, cv::Size centre_size) {
  oximetry::OximetryMaps out;
  out.sto2 = registration::warpToFixed(maps.sto2, reg, centre_size);
  out.thb = registration::warpToFixed(maps.thb, reg, centre_size);
  out.residual = registration::warpToFixed(maps.residual, reg, centre_size);
  out.quality = registration::warpToFixed(maps.quality, reg, centre_size, spectral::kQualityOutsideView);
  return out;
}

cv::Mat overlay(const cv::Mat& centre_view_bgr, const cv::Mat& sto2_centre, double alpha) {
  cv::Mat base;
  if (centre_view_bgr.channels() == 1) {
    cv::cvtColor(centre_view_bgr, base, cv::COLOR_GRAY2BGR);
  } else {
    base = centre_view_bgr.clone();
  }
  if (base.depth() != CV_8U) base.convertTo(base, CV_8U, 1.0 / 257.0);
  for (int y = 0; y < base.rows && y < sto2_centre.rows; ++y) {
    cv::Vec3b* b = base.ptr<cv::Vec3b>(y);
    const float* s = sto2_centre.ptr<float>(y);
    for (int x = 0; x < base.cols && x < sto2_centre.cols; ++x) {
      if (!std::isfinite(s[x])) continue;
      const cv::Vec3b c = oximetry::sto2Colour(s[x]);
      for (int k = 0; k < 3; ++k)
        b[x][k] = cv::saturate_cast<uint8_t>((1.0 - alpha) * b[x][k] + alpha * c[k]);
    }
  }
  return base;
}

StatusOr<std::vector<Region>> readRegions(const std::filesystem::path& path) {
  MVHSI_ASSIGN_OR_RETURN(std::string text, readFile(path));
  std::vector<Region> out;
  try {
    const auto j = nlohmann::json::parse(text);
    const nlohmann::json list = j.contains("regions") ? j["regions"] : nlohmann::json::array({j});
    size_t i = 0;
    for (const auto& r : list) {
      Region region;
      region.name = r.value("name", fmt::format("region_{}", i));
      const std::string frame = r.value("frame", std::string("centre_view"));
      if (frame != "centre_view" && frame != "ccd") {
        return absl::InvalidArgumentError(fmt::format(
            "{}: regions[{}].frame is '{}', expected 'centre_view' or 'ccd'", path.string(), i, frame));
      }
      region.ccd_frame = frame == "ccd";
      if (!r.contains("polygon") || !r["polygon"].is_array()) {
        return absl::InvalidArgumentError(
            fmt::format("{}: regions[{}] has no 'polygon' array", path.string(), i));
      }
      for (const auto& p : r["polygon"]) {
        region.polygon.emplace_back(p.at(0).get<float>(), p.at(1).get<float>());
      }
      if (region.polygon.size() < 3) {
        return absl::InvalidArgumentError(fmt::format("{}: regions[{}].polygon has {} points, needs ≥ 3",
                                                      path.string(), i, region.polygon.size()));
      }
      out.push_back(std::move(region));
      ++i;
    }
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(
        fmt::format("{}: malformed regions file ({})", path.string(), e.what()));
  }
  return out;
}

StatusOr<RegionStats> regionStats(const Region& region, const oximetry::OximetryMaps& maps,
                                  const registration::Registration& reg, const PointOximetry* values,
                                  const std::vector<cv::Point2f>* centre_px) {
  if (region.polygon.size() < 3) {
    return absl::InvalidArgumentError(fmt::format("region '{}': polygon needs ≥ 3 points", region.name));
  }
  RegionStats s;
  s.name = region.name;
  const cv::Matx33d Hinv = reg.moving_to_fixed.inv();
  std::vector<cv::Point> ccd_poly;
  // fillPoly takes integer vertices; 4 fractional bits keep the boundary to 1/16 px.
  constexpr int kShift = 4;
  for (const auto& p : region.polygon) {
    const cv::Point2d c = region.ccd_frame ? cv::Point2d(p) : applyH(Hinv, cv::Point2d(p));
    ccd_poly.emplace_back(static_cast<int>(std::lround(c.x * (1 << kShift))),
                          static_cast<int>(std::lround(c.y * (1 << kShift))));
  }
  cv::Mat mask = cv::Mat::zeros(maps.sto2.size(), CV_8U);
  cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{ccd_poly}, cv::Scalar(1), cv::LINE_8, kShift);
  s.pixels = oximetry::summarizeMaps(maps, mask);
  if (values && centre_px && centre_px->size() == values->sto2.size()) {
    std::vector<cv::Point2f> poly_centre;
    for (const auto& p : region.polygon) {
      poly_centre.push_back(region.ccd_frame ? cv::Point2f(applyH(reg.moving_to_fixed, cv::Point2d(p))) : p);
    }
    double sum = 0.0, sum2 = 0.0;
    for (size_t i = 0; i < centre_px->size(); ++i) {
      const cv::Point2f& c = (*centre_px)[i];
      if (!std::isfinite(c.x) || cv::pointPolygonTest(poly_centre, c, false) < 0) continue;
      ++s.points;
      const float v = values->sto2[i];
      if (!std::isfinite(v)) continue;
      ++s.valid_points;
      sum += v;
      sum2 += static_cast<double>(v) * v;
    }
    if (s.valid_points > 0) {
      const double n = static_cast<double>(s.valid_points);
      s.mean_sto2_points = sum / n;
      s.sd_sto2_points =
          s.valid_points > 1 ? std::sqrt(std::max(0.0, (sum2 - sum * sum / n) / (n - 1.0))) : 0.0;
    }
  }
  return s;
}

nlohmann::json regionStatsJson(const RegionStats& s) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"name", s.name},
          {"pixels", s.pixels.pixels},
          {"valid_pixels", s.pixels.valid_pixels},
          {"mean_sto2", num(s.pixels.mean_sto2)},
          {"sd_sto2", num(s.pixels.sd_sto2)},
          {"median_sto2", num(s.pixels.median_sto2)},
          {"mean_thb_uM_cm", num(s.pixels.mean_thb)},
          {"points", s.points},
          {"valid_points", s.valid_points},
          {"mean_sto2_points", num(s.mean_sto2_points)},
          {"sd_sto2_points", num(s.sd_sto2_points)}};
}

}  // namespace mvhsi::fusion
