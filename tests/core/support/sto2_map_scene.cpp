// SPDX-License-Identifier: Apache-2.0
#include "tests/core/support/sto2_map_scene.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <system_error>
#include <vector>

#include "core/base/atomic_file.h"
#include "core/io/tiff.h"
#include "sim/render_output.h"
#include "sim/scene_library.h"

namespace mvhsi::testing {
namespace {

namespace fs = std::filesystem;

std::map<std::string, std::string> rigParams(int ccd_div) {
  constexpr int kDslrDiv = 4;
  return {{"dslr.width", std::to_string(4288 / kDslrDiv)},
          {"dslr.height", std::to_string(2848 / kDslrDiv)},
          {"dslr.pixel_pitch_mm", fmt::format("{}", 0.0055 * kDslrDiv)},
          {"ccd.width", std::to_string(1344 / ccd_div)},
          {"ccd.height", std::to_string(1024 / ccd_div)},
          {"ccd.pixel_pitch_mm", fmt::format("{}", 0.00645 * ccd_div)}};
}

StatusOr<fs::path> shotDir(const fs::path& dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_directory() && fs::exists(e.path() / "manifest.json")) return e.path();
  }
  return absl::NotFoundError(fmt::format("{}: no shot directory (with manifest.json) inside", dir.string()));
}

StatusOr<cv::Mat> truthMap(const fs::path& shot, const char* name) {
  return io::readTiff(shot / "truth" / name, {.channels = io::TiffChannels::kData});
}

// Median distance between the 3-D points of neighbouring tissue pixels.
double footprintMm(const cv::Mat& point, const cv::Mat& truth) {
  std::vector<float> d;
  for (int y = 0; y + 1 < point.rows; y += 3) {
    for (int x = 0; x + 1 < point.cols; x += 3) {
      if (!std::isfinite(truth.at<float>(y, x)) || !std::isfinite(truth.at<float>(y, x + 1)) ||
          !std::isfinite(truth.at<float>(y + 1, x)))
        continue;
      const cv::Vec3f p = point.at<cv::Vec3f>(y, x);
      d.push_back(static_cast<float>(cv::norm(point.at<cv::Vec3f>(y, x + 1) - p)));
      d.push_back(static_cast<float>(cv::norm(point.at<cv::Vec3f>(y + 1, x) - p)));
    }
  }
  if (d.empty()) return std::nan("");
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

double median(std::vector<float> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

StatusOr<Sto2Scene> woundScene(const fs::path& dir, int ccd_div,
                               const std::map<std::string, std::string>& extra) {
  if (!fs::exists(dir / "scene.json")) {
    auto params = rigParams(ccd_div);
    for (const auto& [k, v] : extra) params[k] = v;
    auto setup = sim::SceneLibrary::builtin().load("wound_model", params);
    if (!setup.ok()) return setup.status();
    sim::RenderOutputOptions o;
    o.truth = sim::TruthLevel::Compact;
    MVHSI_RETURN_IF_ERROR(sim::writeSceneRender(*setup, o, dir));
  }
  Sto2Scene s;
  MVHSI_ASSIGN_OR_RETURN(s.shot, shotDir(dir));
  oximetry::OximetryRequest req;
  req.cube = s.shot;
  MVHSI_ASSIGN_OR_RETURN(s.run, oximetry::runOximetry(req, spectral::ExtinctionTable::prahl()));
  MVHSI_ASSIGN_OR_RETURN(s.truth_sto2, truthMap(s.shot, "ccd_sto2.tiff"));
  MVHSI_ASSIGN_OR_RETURN(s.truth_object, truthMap(s.shot, "ccd_object_id.tiff"));
  MVHSI_ASSIGN_OR_RETURN(const cv::Mat point, truthMap(s.shot, "ccd_point.tiff"));
  s.pixel_mm = footprintMm(point, s.truth_sto2);
  MVHSI_ASSIGN_OR_RETURN(const std::string text, readFile(s.shot / "truth/shot.json"));
  const auto truth = nlohmann::json::parse(text);
  s.skin_sto2 = truth.at("skin").at("sto2").get<double>();
  s.wound_sto2 = truth.at("wound_bed").at("sto2").get<double>();
  return s;
}

double edgeWidthMm(const Sto2Scene& scene, const cv::Mat& map, double level_from_mm) {
  const cv::Mat& t = scene.truth_sto2;
  const double mid = 0.5 * (scene.skin_sto2 + scene.wound_sto2);
  const bool wound_low = scene.wound_sto2 < scene.skin_sto2;
  cv::Mat inside(t.size(), CV_8UC1), outside(t.size(), CV_8UC1);
  for (int y = 0; y < t.rows; ++y) {
    for (int x = 0; x < t.cols; ++x) {
      const float v = t.at<float>(y, x);
      const bool wound = std::isfinite(v) && (wound_low ? v < mid : v > mid);
      inside.at<uint8_t>(y, x) = wound ? 255 : 0;
      outside.at<uint8_t>(y, x) = wound ? 0 : 255;
    }
  }
  cv::Mat d_in, d_out;  // distance to the nearest non-wound / wound pixel
  cv::distanceTransform(inside, d_in, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::distanceTransform(outside, d_out, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  const double level_px = level_from_mm / scene.pixel_mm, window_px = 0.5 / scene.pixel_mm;
  const double reach_px = level_px + window_px;
  const int bins = static_cast<int>(std::ceil(2.0 * reach_px / 0.5));
  std::vector<double> sum(bins, 0.0), count(bins, 0.0);
  for (int y = 0; y < t.rows; ++y) {
    for (int x = 0; x < t.cols; ++x) {
      const float m = map.at<float>(y, x);
      if (!std::isfinite(m) || !std::isfinite(t.at<float>(y, x))) continue;
      const double d = inside.at<uint8_t>(y, x) ? -d_in.at<float>(y, x) + 0.5 : d_out.at<float>(y, x) - 0.5;
      const int b = static_cast<int>(std::floor((d + reach_px) / 0.5));
      if (b < 0 || b >= bins) continue;
      sum[b] += m;
      count[b] += 1.0;
    }
  }
  auto plateau = [&](int from, int to) {
    double s = 0.0, n = 0.0;
    for (int b = from; b < to; ++b) {
      s += sum[b];
      n += count[b];
    }
    return n > 0 ? s / n : std::nan("");
  };
  const int window_bins = static_cast<int>(std::round(window_px / 0.5));
  const double in = plateau(0, window_bins), out = plateau(bins - window_bins, bins);
  std::vector<double> p(bins, std::nan(""));
  for (int b = 0; b < bins; ++b)
    if (count[b] > 0) p[b] = (sum[b] / count[b] - in) / (out - in);
  auto pos = [&](int b) { return (b + 0.5) * 0.5 - reach_px; };
  // Bins the distance transform never lands in (its values are √(i² + j²)) are skipped. 10 %: first crossing
  // from the wound side; 90 %: first crossing from the skin side.
  std::vector<int> valid;
  for (int b = window_bins; b < bins - window_bins; ++b)
    if (std::isfinite(p[b])) valid.push_back(b);
  auto cross = [&](int lo, int hi, double level) {
    return pos(lo) + (pos(hi) - pos(lo)) * (level - p[lo]) / (p[hi] - p[lo]);
  };
  double d10 = std::nan(""), d90 = std::nan("");
  for (size_t i = 1; i < valid.size() && std::isnan(d10); ++i) {
    if (p[valid[i - 1]] < 0.1 && p[valid[i]] >= 0.1) d10 = cross(valid[i - 1], valid[i], 0.1);
  }
  for (size_t i = valid.size() - 1; i > 0 && std::isnan(d90); --i) {
    if (p[valid[i]] > 0.9 && p[valid[i - 1]] <= 0.9) d90 = cross(valid[i - 1], valid[i], 0.9);
  }
  return (d90 - d10) * scene.pixel_mm;
}

MapScore scoreMap(const Sto2Scene& scene, const cv::Mat& shown, double sigma_mm, int patch_px) {
  MapScore s;
  const cv::Mat& t = scene.truth_sto2;
  double se = 0.0;
  for (int y = 0; y < t.rows; ++y) {
    for (int x = 0; x < t.cols; ++x) {
      const float m = shown.at<float>(y, x), v = t.at<float>(y, x);
      if (!std::isfinite(m)) continue;
      if (!std::isfinite(v)) {
        ++s.background_shown;
        continue;
      }
      se += (m - v) * (m - v);
      ++s.pixels;
    }
  }
  s.rmse_pp = s.pixels ? 100.0 * std::sqrt(se / s.pixels) : std::nan("");
  double pse = 0.0;
  for (int y0 = 0; y0 + patch_px <= t.rows; y0 += patch_px) {
    for (int x0 = 0; x0 + patch_px <= t.cols; x0 += patch_px) {
      std::vector<float> est;
      double tsum = 0.0;
      bool clean = true;
      for (int y = y0; y < y0 + patch_px && clean; ++y) {
        for (int x = x0; x < x0 + patch_px; ++x) {
          const float v = t.at<float>(y, x), m = shown.at<float>(y, x);
          if (!std::isfinite(v)) continue;
          clean = std::min(std::abs(v - scene.skin_sto2), std::abs(v - scene.wound_sto2)) < 0.01;
          if (!clean) break;
          if (std::isfinite(m)) {
            est.push_back(m);
            tsum += v;
          }
        }
      }
      if (!clean || est.size() < 0.9 * patch_px * patch_px) continue;
      const double e = median(est) - tsum / est.size();
      pse += e * e;
      ++s.patches;
    }
  }
  s.patch_rmse_pp = s.patches ? 100.0 * std::sqrt(pse / s.patches) : std::nan("");
  const double from_mm = 0.5 + 3.0 * sigma_mm;
  s.edge_width_mm = edgeWidthMm(scene, shown, from_mm);
  s.truth_edge_width_mm = edgeWidthMm(scene, t, from_mm);
  return s;
}

}  // namespace mvhsi::testing
