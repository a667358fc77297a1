// SPDX-License-Identifier: Apache-2.0
#include "core/recon/single_pair.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "core/recon/local_surface.h"
#include "core/recon/mask_counts.h"

namespace mvhsi::recon {
namespace {

// The support must extend at least this share of the support radius across its narrowest direction (a
// uniform disc has R/2, a band R/4 wide ≈ R/14).
constexpr double kMinExtent = 0.15;
constexpr int kTile = 16;  // single-pair points are judged tile by tile, each tile against one fit
// Removing off-surface matches judges every matched point, so its fits are the bulk of the evidence rules'
// cost: they sample the rig's ≈ 96-px windows every second pixel (48 a side; a quarter of the work). A
// rejection needs no more. Confirming a single pair's depth does: with every second support point, the fits
// confirmed wrong depths up to 2 mm off on the simulated wound model (SimAcceptance/WeakTexture).
constexpr int kOffSurfaceFitSampleSide = 48;

double medianDepth(const PointCloud& c, const cv::Mat& select) {
  std::vector<float> zs;
  for (int v = 0; v < c.xyz.rows; v += 7)
    for (int u = 0; u < c.xyz.cols; u += 7)
      if (select.at<uint8_t>(v, u)) zs.push_back(c.xyz.at<cv::Vec3f>(v, u)[2]);
  if (zs.empty()) return 0;
  std::nth_element(zs.begin(), zs.begin() + static_cast<std::ptrdiff_t>(zs.size() / 2), zs.end());
  return zs[zs.size() / 2];
}

// The pair's own surface normal at (u, v) from whichever neighbours within ±2 px it has along each axis
// (central where both sides have one, else one-sided): on a steep flank a pair's depths are patchy (its
// matches there are fewer and less precise), and a missing neighbour must not leave its surface unknown.
// False where an axis has none.
bool pairSurfaceNormalOneSided(const cv::Mat& depth, const cv::Mat& rays, int u, int v, cv::Vec3d* normal) {
  const auto point = [&](int x, int y, cv::Vec3d* p) {
    if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) return false;
    const double z = depth.at<float>(y, x);
    if (!std::isfinite(z)) return false;
    const cv::Vec2d r = rays.at<cv::Vec2d>(y, x);
    *p = cv::Vec3d(r[0] * z, r[1] * z, z);
    return true;
  };
  const auto tangent = [&](int dx, int dy, cv::Vec3d* t) {
    for (const auto& [a, b] : {std::pair{-2, 2}, std::pair{-1, 1}, std::pair{0, 2}, std::pair{-2, 0},
                               std::pair{0, 1}, std::pair{-1, 0}}) {
      cv::Vec3d p, q;
      if (point(u + a * dx, v + a * dy, &p) && point(u + b * dx, v + b * dy, &q)) {
        *t = q - p;
        return true;
      }
    }
    return false;
  };
  cv::Vec3d tu, tv, centre;
  if (!point(u, v, &centre) || !tangent(1, 0, &tu) || !tangent(0, 1, &tv)) return false;
  cv::Vec3d n = tu.cross(tv);
  const double len = cv::norm(n);
  if (!(len > 0)) return false;
  n /= len;
  *normal = n.dot(centre) > 0 ? -n : n;
  return true;
}

// Whether the estimate's own surface faces its camera clearly better than every other camera: the reason the
// other pairs have no agreeing match.
bool seenBestByItsCamera(const cv::Mat& depth, const cv::Mat& rays, int u, int v, size_t k,
                         const FusionOptions& o) {
  cv::Vec3d normal;
  if (!pairSurfaceNormal(depth, rays, u, v, 2, &normal) &&
      !pairSurfaceNormal(depth, rays, u, v, 1, &normal) &&
      !pairSurfaceNormalOneSided(depth, rays, u, v, &normal))
    return false;
  const double z = depth.at<float>(v, u);
  const cv::Vec2d r = rays.at<cv::Vec2d>(v, u);
  const cv::Vec3d X(r[0] * z, r[1] * z, z);
  double own = -2, other = -2;
  for (size_t j = 0; j < o.camera_centres.size(); ++j) {
    const cv::Vec3d to_cam = o.camera_centres[j] - X;
    const double c = normal.dot(to_cam) / cv::norm(to_cam);
    (j == k ? own : other) = std::max(j == k ? own : other, c);
  }
  return own >= o.min_visibility_cos && own - other >= o.visibility_margin;
}

void removePoint(PointCloud* c, int u, int v) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c->xyz.at<cv::Vec3f>(v, u) = cv::Vec3f(nan, nan, nan);
  c->pairs.at<uint8_t>(v, u) = 0;
  c->confidence.at<float>(v, u) = 0;
  c->spread_mm.at<float>(v, u) = nan;
}

// The support radius in pixels at the cloud's median depth.
int supportRadiusPx(const PointCloud& c, const SinglePairOptions& o, double focal_px) {
  const double z_med = medianDepth(c, c.pairs > 0);
  return std::max(4, static_cast<int>(std::lround(o.support_radius_mm * focal_px / std::max(z_med, 1.0))));
}

// The neighbouring-surface rule over one pass: every pending single-pair point near `support` (points the
// surface rests on) is judged against the quadratic through the support around its tile. `keep` and `drop`
// receive the points the surface confirms or rejects (255); the others stay pending. With `grown` (the
// points that joined the support in the previous pass), only tiles with one of them within R are judged:
// everything a tile's verdicts depend on (its fit, the distance to the support, the support's quadrants) lies
// within R of it, so an unchanged tile would again leave its pending points pending.
void judgeBySurface(const PointCloud& c, const cv::Mat& pending, const cv::Mat& support,
                    const std::vector<double>& mm_per_px_at_1mm, const cv::Mat& single_pair,
                    const FusionOptions& fusion, const SinglePairOptions& o, double tolerance_px, int R,
                    const cv::Mat* grown, int fit_sample_side, cv::Mat* keep, cv::Mat* drop) {
  double mean_unit = 0;
  for (double m : mm_per_px_at_1mm) mean_unit += m / static_cast<double>(mm_per_px_at_1mm.size());
  const int W = c.xyz.cols, H = c.xyz.rows;
  // Distance (px) of every pixel to the nearest support point: the surface decides within R/2 of one.
  cv::Mat to_support;
  cv::distanceTransform(~support, to_support, cv::DIST_L2, 3);
  // Support in every quadrant within R: the surface interpolates there, and may also reject.
  const MaskCounts support_counts(support);
  const std::optional<MaskCounts> grown_counts = grown ? std::optional<MaskCounts>(*grown) : std::nullopt;
  const auto changedNear = [&](const cv::Rect& tile) {
    return !grown_counts ||
           grown_counts->count(tile.x - R, tile.y - R, tile.br().x - 1 + R, tile.br().y - 1 + R) > 0;
  };
  *keep = cv::Mat::zeros(H, W, CV_8U);
  *drop = cv::Mat::zeros(H, W, CV_8U);
  const int tx = (W + kTile - 1) / kTile, ty = (H + kTile - 1) / kTile;
  cv::parallel_for_(cv::Range(0, tx * ty), [&](const cv::Range& range) {
    for (int t = range.start; t < range.end; ++t) {
      const int u0 = (t % tx) * kTile, v0 = (t / tx) * kTile;
      const cv::Rect tile(u0, v0, std::min(kTile, W - u0), std::min(kTile, H - v0));
      if (cv::countNonZero(pending(tile)) == 0 || !changedNear(tile)) continue;
      cv::Mat near;
      cv::compare(to_support(tile), 0.5 * R, near, cv::CMP_LE);
      if (cv::countNonZero(near & pending(tile)) == 0) continue;
      // Judged in depth (focal 0: rms_normal_mm = rms_mm): a fit on a flank that explains its points only
      // along the normal extrapolates their depths too loosely to confirm a single pair's depth.
      const auto fit = fitLocalSurface(c, support, tile, R, 0, fit_sample_side);
      if (!fit || fit->kept < 0.8 * fit->samples || fit->rms_mm > o.max_fit_rms_mm) continue;
      // A surface known only along a strip (an edge's points, a silhouette's) decides nothing across it.
      if (fit->narrow_extent_px < kMinExtent * R) continue;
      for (int v = tile.y; v < tile.y + tile.height; ++v)
        for (int u = tile.x; u < tile.x + tile.width; ++u) {
          if (!pending.at<uint8_t>(v, u) || to_support.at<float>(v, u) > 0.5 * R) continue;
          // The pair behind a single-pair point; a fused point is judged in the pairs' mean disparity pixel.
          const int k1 = single_pair.at<uint8_t>(v, u);
          const double unit = k1 ? mm_per_px_at_1mm[static_cast<size_t>(k1 - 1)] : mean_unit;
          const double z = c.xyz.at<cv::Vec3f>(v, u)[2];
          // Within the fusion's tolerance of the surface: one disparity pixel plus the surface's own depth
          // step per pixel (capped as in the fusion), scaled by tolerance_px.
          const double zs = fit->depthAt(u, v);
          const double step = std::max(std::abs(fit->depthAt(u + 1, v) - fit->depthAt(u - 1, v)),
                                       std::abs(fit->depthAt(u, v + 1) - fit->depthAt(u, v - 1))) /
                              2;
          const double w = zs * zs * unit;
          const double tol =
              tolerance_px *
              (w + (fusion.slope_tolerance ? std::min(step, fusion.max_slope_factor * w) : 0.0));
          if (std::abs(z - zs) <= tol)
            keep->at<uint8_t>(v, u) = 255;
          else if (support_counts.surrounded(u, v, R))
            drop->at<uint8_t>(v, u) = 255;
        }
    }
  });
}

}  // namespace

SinglePairStats confirmSinglePairPoints(PointCloud* c, const cv::Mat& single_pair,
                                        const std::vector<cv::Mat>& depth, const std::vector<cv::Mat>& score,
                                        const std::vector<double>& mm_per_px_at_1mm, const cv::Mat& rays,
                                        const FusionOptions& fusion, double focal_px, int window_px,
                                        const SinglePairOptions& o) {
  SinglePairStats st;
  st.candidates = cv::countNonZero(single_pair);
  if (!o.enabled || st.candidates == 0) return st;
  const int W = c->xyz.cols, H = c->xyz.rows;
  const int R = supportRadiusPx(*c, o, focal_px);
  // Rule 1, grown outwards: the surface starts from the multi-pair points; the single-pair points it confirms
  // join it, and the next pass judges the points near them, until a pass confirms nothing. A wrong match is
  // never confirmed this way (it is pixels of disparity off any smooth continuation), so the surface grows
  // only along the true one.
  cv::Mat support = c->pairs >= 2;
  cv::Mat pending = single_pair > 0;
  cv::Mat removed = cv::Mat::zeros(H, W, CV_8U);
  cv::Mat grown;  // the previous pass's confirmed points; none before the first pass (every tile is judged)
  for (int pass = 0; pass < o.max_passes; ++pass) {
    cv::Mat keep, drop;
    judgeBySurface(*c, pending, support, mm_per_px_at_1mm, single_pair, fusion, o, o.tolerance_px, R,
                   pass > 0 ? &grown : nullptr, kFitSampleSide, &keep, &drop);
    const int kept = cv::countNonZero(keep), dropped = cv::countNonZero(drop);
    st.by_surface += kept + dropped;
    st.kept_surface += kept;
    support |= keep;
    removed |= drop;
    pending &= ~(keep | drop);
    if (kept == 0) break;
    grown = keep;
  }
  // Rule 2 for the rest: its own surface must cover its window, its camera see it clearly best, its score be
  // strong. Valid depths of each pair on each side of a pixel's window: at least a quarter of each half, or
  // the window reaches past the end of the surface (a silhouette) and matched the silhouette.
  std::vector<cv::Mat> own_ii(depth.size());
  for (size_t k = 0; k < depth.size(); ++k) cv::integral(depth[k] == depth[k], own_ii[k], CV_32S);
  const int h = window_px / 2;
  const auto ownSurfaceAround = [&](size_t k, int u, int v) {
    if (u - h < 0 || v - h < 0 || u + h >= W || v + h >= H) return false;
    const cv::Mat& ii = own_ii[k];
    const auto valid = [&](int x0, int y0, int x1, int y1) {  // [x0, x1] × [y0, y1], in pixels
      return (ii.at<int>(y1 + 1, x1 + 1) - ii.at<int>(y0, x1 + 1) - ii.at<int>(y1 + 1, x0) +
              ii.at<int>(y0, x0)) /
             255;
    };
    const int quarter = h * (2 * h + 1) / 4;
    return valid(u - h, v - h, u - 1, v + h) >= quarter && valid(u + 1, v - h, u + h, v + h) >= quarter &&
           valid(u - h, v - h, u + h, v - 1) >= quarter && valid(u - h, v + 1, u + h, v + h) >= quarter;
  };
  const bool visibility = fusion.camera_centres.size() == depth.size() && fusion.visibility_margin > 0;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      if (!pending.at<uint8_t>(v, u)) continue;
      const size_t k = static_cast<size_t>(single_pair.at<uint8_t>(v, u) - 1);
      bool keep = false;
      if (!ownSurfaceAround(k, u, v))
        ++st.past_surface;
      else if (!visibility || !seenBestByItsCamera(depth[k], rays, u, v, k, fusion))
        ++st.not_visible;
      else if (score[k].at<float>(v, u) < o.min_score)
        ++st.weak;
      else
        keep = true, ++st.kept_visible;
      if (!keep) removed.at<uint8_t>(v, u) = 255;
    }
  st.removed = cv::countNonZero(removed);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u)
      if (removed.at<uint8_t>(v, u)) removePoint(c, u, v);
  return st;
}

int removeOffSurfaceMatches(PointCloud* c, const std::vector<double>& mm_per_px_at_1mm,
                            const FusionOptions& fusion, double focal_px, const SinglePairOptions& o) {
  if (!(o.off_surface_tolerance_px > 0) || c->pairs.empty() || mm_per_px_at_1mm.empty()) return 0;
  const cv::Mat matched = c->pairs > 0;
  const cv::Mat no_pair = cv::Mat::zeros(matched.size(), CV_8U);
  cv::Mat keep, drop;
  judgeBySurface(*c, matched, matched, mm_per_px_at_1mm, no_pair, fusion, o, o.off_surface_tolerance_px,
                 supportRadiusPx(*c, o, focal_px), nullptr, kOffSurfaceFitSampleSide, &keep, &drop);
  const int n = cv::countNonZero(drop);
  for (int v = 0; v < drop.rows; ++v)
    for (int u = 0; u < drop.cols; ++u)
      if (drop.at<uint8_t>(v, u)) removePoint(c, u, v);
  return n;
}

}  // namespace mvhsi::recon
