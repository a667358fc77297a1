// SPDX-License-Identifier: Apache-2.0
#include "core/recon/reconstructor.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <new>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/recon/match_precision.h"

namespace mvhsi::recon {
namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Normalised rays of every pixel of `cam`: exact on a 4-px grid, bilinear in between (the inverse
// distortion is smooth: the interpolation error is < 1e-3 px at the corners of an 18 mm lens's frame).
cv::Mat rayTable(const calib::CameraModel& cam) {
  constexpr int kStep = 4;
  const int W = cam.image_size.width, H = cam.image_size.height;
  const int gw = W / kStep + 2, gh = H / kStep + 2;
  std::vector<cv::Point2d> px;
  px.reserve(static_cast<size_t>(gw) * gh);
  for (int j = 0; j < gh; ++j)
    for (int i = 0; i < gw; ++i) px.emplace_back(i * kStep, j * kStep);
  const auto n = cam.normalise(px);
  cv::Mat grid(gh, gw, CV_64FC2);
  for (int j = 0; j < gh; ++j)
    for (int i = 0; i < gw; ++i)
      grid.at<cv::Vec2d>(j, i) =
          cv::Vec2d(n[static_cast<size_t>(j * gw + i)].x, n[static_cast<size_t>(j * gw + i)].y);
  cv::Mat rays(H, W, CV_64FC2);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
    for (int v = r.start; v < r.end; ++v) {
      const int j = v / kStep;
      const double fy = double(v - j * kStep) / kStep;
      for (int u = 0; u < W; ++u) {
        const int i = u / kStep;
        const double fx = double(u - i * kStep) / kStep;
        const cv::Vec2d a = grid.at<cv::Vec2d>(j, i), b = grid.at<cv::Vec2d>(j, i + 1),
                        c = grid.at<cv::Vec2d>(j + 1, i), d = grid.at<cv::Vec2d>(j + 1, i + 1);
        rays.at<cv::Vec2d>(v, u) = (1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * c + fx * d);
      }
    }
  });
  return rays;
}

cv::Mat toGrey32(const cv::Mat& view) {
  cv::Mat g;
  if (view.channels() == 3)
    cv::cvtColor(view, g, cv::COLOR_BGR2GRAY);
  else if (view.channels() == 4)
    cv::cvtColor(view, g, cv::COLOR_BGRA2GRAY);
  else
    g = view;
  cv::Mat f;
  g.convertTo(f, CV_32F);
  return f;
}

cv::Mat toColour8(const cv::Mat& view) {
  cv::Mat c;
  if (view.channels() == 1)
    cv::cvtColor(view, c, cv::COLOR_GRAY2BGR);
  else if (view.channels() == 4)
    cv::cvtColor(view, c, cv::COLOR_BGRA2BGR);
  else
    c = view;
  if (c.depth() == CV_8U) return c;
  cv::Mat out;
  c.convertTo(out, CV_8U, c.depth() == CV_16U ? 1.0 / 257.0 : 1.0);
  return out;
}

// m(y, x) of a CV_32F map, NaN outside it.
float valueOrNaN(const cv::Mat& m, int x, int y) {
  return x >= 0 && y >= 0 && x < m.cols && y < m.rows ? m.at<float>(y, x) : kNaN;
}

// Whether the 2×2 disparities at (x0, y0) lie on a smooth surface rather than across a depth edge: each
// step between them matches the steps just outside (second differences ≤ 1 px, the same bound as the
// plain edge test), so a steep slope passes and a jump, flat on both sides, does not.
bool continuesGradient(const cv::Mat& D, int x0, int y0) {
  constexpr float kMaxSecondDifference = 1.0f;
  // Four samples a, b, c, d along a line, the pair (b, c) in the middle.
  const auto smooth = [](float a, float b, float c, float d) {
    const float step = c - b;
    return std::abs(step - (b - a)) <= kMaxSecondDifference &&
           std::abs((d - c) - step) <= kMaxSecondDifference;
  };
  for (int y = y0; y <= y0 + 1; ++y)
    if (!smooth(valueOrNaN(D, x0 - 1, y), valueOrNaN(D, x0, y), valueOrNaN(D, x0 + 1, y),
                valueOrNaN(D, x0 + 2, y)))
      return false;
  for (int x = x0; x <= x0 + 1; ++x)
    if (!smooth(valueOrNaN(D, x, y0 - 1), valueOrNaN(D, x, y0), valueOrNaN(D, x, y0 + 1),
                valueOrNaN(D, x, y0 + 2)))
      return false;
  return true;
}

}  // namespace

const calib::PairRectification& Reconstructor::rectification(views::View v) const {
  for (const auto& p : pairs_)
    if (p.view == v) return p.rect;
  return pairs_.front().rect;
}

StatusOr<std::unique_ptr<Reconstructor>> Reconstructor::create(const views::Rig& rig,
                                                               const ReconstructionOptions& options) {
  std::unique_ptr<Reconstructor> r(new Reconstructor());
  r->rig_ = rig;
  r->options_ = options;
  if (options.pairs.empty()) return absl::InvalidArgumentError("reconstruction: no pairs selected");
  if (options.window < 3 || options.window % 2 == 0)
    return absl::InvalidArgumentError(
        fmt::format("reconstruction: window must be odd and ≥ 3, got {}", options.window));
  double z0 = options.z_min_mm, z1 = options.z_max_mm;
  if (z0 == 0 && z1 == 0) z0 = rig.volume.z_min_mm, z1 = rig.volume.z_max_mm;
  if (!(z0 > 0) || !(z1 > z0))
    return absl::InvalidArgumentError(fmt::format(
        "reconstruction: depth range [{}, {}] mm is empty (set the rig's working volume or --z-range)", z0,
        z1));
  r->options_.z_min_mm = z0;
  r->options_.z_max_mm = z1;
  MVHSI_RETURN_IF_ERROR(stereo::makeStereoMatcher(options.matcher).status());  // an unknown name, early
  const calib::CameraModel centre = rig.viewCamera(views::View::kCentre);
  r->rays_ = rayTable(centre);
  const cv::Mat centre_mask = rig.layout.viewMask(views::View::kCentre);
  // Outline of the centre view's valid region: where rectified content must exist.
  std::vector<cv::Point2d> region;
  {
    std::vector<std::vector<cv::Point>> contours;
    cv::Mat m = centre_mask.clone();
    cv::findContours(m, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    for (const auto& c : contours)
      for (const auto& p : c) region.emplace_back(p.x, p.y);
    if (region.size() < 3) return absl::InvalidArgumentError("rig: the centre view has no valid pixels");
  }
  const int erode = options.window / 2 + 1;
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * erode + 1, 2 * erode + 1));
  for (views::View v : options.pairs) {
    if (v == views::View::kCentre)
      return absl::InvalidArgumentError("reconstruction: 'centre' is not a pair");
    Pair p;
    p.view = v;
    MVHSI_ASSIGN_OR_RETURN(p.matcher, stereo::makeStereoMatcher(options.matcher));
    const calib::CameraModel cam = rig.viewCamera(v);
    MVHSI_ASSIGN_OR_RETURN(p.rect, calib::rectifyPair(centre, cam, rig.pairPose(v), z0, z1, region));
    cv::Mat lx, ly, rx, ry;
    calib::rectificationMaps(p.rect, centre, cam, &lx, &ly, &rx, &ry);
    cv::remap(centre_mask, p.left_mask, lx, ly, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
    cv::remap(rig.layout.viewMask(v), p.right_mask, rx, ry, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
    // A window straddling a view's edge sees another view: keep only pixels whose window is inside.
    cv::erode(p.left_mask, p.left_mask, kernel);
    cv::erode(p.right_mask, p.right_mask, kernel);
    cv::convertMaps(lx, ly, p.lx, p.ly, CV_16SC2);
    cv::convertMaps(rx, ry, p.rx, p.ry, CV_16SC2);
    p.centre_to_rect.create(centre.image_size, CV_32FC2);
    const auto& R = p.rect.R_left;
    const auto& K = p.rect.K_left;
    cv::parallel_for_(cv::Range(0, centre.image_size.height), [&](const cv::Range& rows) {
      for (int y = rows.start; y < rows.end; ++y)
        for (int x = 0; x < centre.image_size.width; ++x) {
          const cv::Vec2d n = r->rays_.at<cv::Vec2d>(y, x);
          const cv::Vec3d q = R * cv::Vec3d(n[0], n[1], 1.0);
          p.centre_to_rect.at<cv::Vec2f>(y, x) =
              cv::Vec2f(static_cast<float>(K(0, 0) * q[0] / q[2] + K(0, 2)),
                        static_cast<float>(K(1, 1) * q[1] / q[2] + K(1, 2)));
        }
    });
    r->pairs_.push_back(std::move(p));
  }
  r->fusion_ = options.fusion;
  r->fusion_.camera_centres.clear();
  for (const Pair& p : r->pairs_) {
    // The virtual camera's centre in the centre camera's frame: X_virtual = R·X + T, so C = −Rᵀ·T.
    const calib::PairPose pose = rig.pairPose(p.view);
    r->fusion_.camera_centres.push_back(-(pose.R.t() * pose.T));
  }
  return r;
}

int Reconstructor::keepInsideMasks(const Pair& p, cv::Mat* disparity, int* inside) {
  // A match counts only where both its windows lie inside their views.
  int valid = 0;
  *inside = 0;
  cv::Mat& D = *disparity;
  for (int y = 0; y < D.rows; ++y) {
    float* d = D.ptr<float>(y);
    const uint8_t* lm = p.left_mask.ptr<uint8_t>(y);
    const uint8_t* rm = p.right_mask.ptr<uint8_t>(y);
    for (int x = 0; x < D.cols; ++x) {
      if (!lm[x]) {
        d[x] = kNaN;
        continue;
      }
      ++*inside;
      if (!std::isfinite(d[x])) continue;
      const int xr = static_cast<int>(std::lround(x - d[x]));
      if (xr < 0 || xr >= D.cols || !rm[xr]) {
        d[x] = kNaN;
        continue;
      }
      ++valid;
    }
  }
  return valid;
}

StatusOr<stereo::DisparityMap> Reconstructor::matchPair(const Pair& p, const cv::Mat& L, const cv::Mat& R,
                                                        PairStats* st) const {
  auto t0 = Clock::now();
  stereo::MatchParams mp;
  mp.min_disparity = p.rect.min_disparity;
  mp.num_disparities = p.rect.num_disparities;
  mp.window = options_.window;
  mp.min_score = options_.min_score;
  mp.uniqueness_ratio = options_.uniqueness_ratio;
  mp.min_texture = options_.min_texture;
  auto dm = p.matcher->match(L, R, mp);
  if (!dm.ok()) return annotate(dm.status(), fmt::format("pair centre–{}", views::viewName(p.view)));
  st->match_ms = msSince(t0);
  int inside = 0;
  int valid = keepInsideMasks(p, &dm->disparity, &inside);
  if (options_.refine.passes > 0 && options_.matcher == "ncc") {
    t0 = Clock::now();
    stereo::SurfaceRefineStats rs;
    auto refined = stereo::refineOnPredictedSurface(*p.matcher, L, R, mp, *dm, options_.refine, &rs);
    if (!refined.ok())
      return annotate(refined.status(), fmt::format("pair centre–{}", views::viewName(p.view)));
    dm = std::move(refined);
    valid = keepInsideMasks(p, &dm->disparity, &inside);
    st->refine_added = rs.added;
    st->refine_replaced = rs.replaced;
    st->refine_ms = msSince(t0);
  }
  st->valid_fraction = inside ? double(valid) / inside : 0;
  return dm;
}

int Reconstructor::depthOnCentreGrid(const Pair& p, const stereo::DisparityMap& dm,
                                     const cv::Mat& centre_mask, cv::Mat* depth, cv::Mat* score) const {
  // Depth of every centre pixel along its ray, from the disparity at its rectified position.
  const cv::Size cs = centre_mask.size();
  cv::Mat z(cs, CV_32F, cv::Scalar(kNaN)), s(cs, CV_32F, cv::Scalar(kNaN));
  const cv::Mat& D = dm.disparity;
  const cv::Mat& S = dm.score;
  std::atomic<int> covered{0};
  cv::parallel_for_(cv::Range(0, cs.height), [&](const cv::Range& rows) {
    int local = 0;
    for (int v = rows.start; v < rows.end; ++v)
      for (int u = 0; u < cs.width; ++u) {
        if (!centre_mask.at<uint8_t>(v, u)) continue;
        const cv::Vec2f q = p.centre_to_rect.at<cv::Vec2f>(v, u);
        const int x0 = static_cast<int>(std::floor(q[0])), y0 = static_cast<int>(std::floor(q[1]));
        if (x0 < 0 || y0 < 0 || x0 + 1 >= D.cols || y0 + 1 >= D.rows) continue;
        const float d00 = D.at<float>(y0, x0), d01 = D.at<float>(y0, x0 + 1), d10 = D.at<float>(y0 + 1, x0),
                    d11 = D.at<float>(y0 + 1, x0 + 1);
        if (!std::isfinite(d00) || !std::isfinite(d01) || !std::isfinite(d10) || !std::isfinite(d11))
          continue;
        const float lo = std::min({d00, d01, d10, d11}), hi = std::max({d00, d01, d10, d11});
        // A depth edge between the samples: no interpolation across it. Beyond ≈ 65° to the line of sight
        // a smooth surface's disparity changes by more than a pixel per pixel too; it is told from an
        // edge by its neighbours continuing the same gradient.
        if (hi - lo > 1.0f && !continuesGradient(D, x0, y0)) continue;
        const float fx = q[0] - x0, fy = q[1] - y0;
        const double d = (1 - fy) * ((1 - fx) * d00 + fx * d01) + fy * ((1 - fx) * d10 + fx * d11);
        const cv::Point3d X = p.rect.triangulate(q[0], q[1], d);
        if (!(X.z > 0)) continue;
        z.at<float>(v, u) = static_cast<float>(X.z);
        float sc = S.at<float>(y0, x0);
        if (!std::isfinite(sc)) sc = 0;
        s.at<float>(v, u) = sc;
        ++local;
      }
    covered += local;
  });
  *depth = z;
  *score = s;
  return covered;
}

StatusOr<Reconstructor::PairDepth> Reconstructor::pairDepth(const Pair& p, const cv::Mat& centre_grey,
                                                            const cv::Mat& view, const cv::Mat& centre_mask,
                                                            PairStats* st) const {
  st->view = p.view;
  st->rectified_size = p.rect.size;
  st->min_disparity = p.rect.min_disparity;
  st->num_disparities = p.rect.num_disparities;
  st->baseline_mm = p.rect.baseline_mm;
  auto t0 = Clock::now();
  const cv::Mat view_grey = toGrey32(view);
  cv::Mat L, R;
  cv::remap(centre_grey, L, p.lx, p.ly, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  cv::remap(view_grey, R, p.rx, p.ry, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  st->rectify_ms = msSince(t0);
  MVHSI_ASSIGN_OR_RETURN(stereo::DisparityMap dm, matchPair(p, L, R, st));
  t0 = Clock::now();
  if (options_.max_disparity_sigma_px > 0) {
    cv::Mat sigma = disparitySigma(L, dm, options_.window);
    if (options_.use_offset_bias) {
      // The match's total error about its centre pixel: noise and offset bias.
      const cv::Mat bias = disparityOffsetBias(L, dm, options_.window);
      cv::sqrt(sigma.mul(sigma) + bias.mul(bias), sigma);
    }
    st->imprecise = cv::countNonZero(sigma > options_.max_disparity_sigma_px);
    dm.disparity.setTo(kNaN, sigma > options_.max_disparity_sigma_px);
  }
  PairDepth out;
  const int covered = depthOnCentreGrid(p, dm, centre_mask, &out.depth, &out.score);
  out.mm_per_px_at_1mm = 1.0 / (p.rect.f_px * p.rect.baseline_mm);
  const int centre_pixels = cv::countNonZero(centre_mask);
  st->centre_coverage = centre_pixels ? double(covered) / centre_pixels : 0;
  st->triangulate_ms = msSince(t0);
  return out;
}

void Reconstructor::cleanUpAndFill(const cv::Mat& centre_mask, Reconstruction* out) const {
  const auto t0 = Clock::now();
  PointCloud& c = out->cloud;
  const double focal = 0.5 * (rig_.camera.fx() + rig_.camera.fy());
  // Neighbours belong to one surface when their depths differ by less than 10 pixels' lateral footprint: a
  // flank up to 84° to the line of sight stays connected (5 px, 79°, cut the steep flanks of a cylinder into
  // islands); a larger step is a depth jump.
  constexpr double kSurfaceStepPx = 10.0;
  if (options_.silhouette_slope_deg > 0)
    out->silhouette_points =
        removeMatchesAtSilhouettes(&c, options_.window / 2 + 1, options_.silhouette_slope_deg);
  if (options_.speckle_max_area_mm2 > 0) {
    // Pixel area of 1 mm² and the sampling step at the working volume's middle depth.
    const double z_mid = 0.5 * (options_.z_min_mm + options_.z_max_mm);
    const double px_per_mm = focal / z_mid;
    out->speckle_points = removeSpeckles(
        &c, static_cast<int>(std::lround(options_.speckle_max_area_mm2 * px_per_mm * px_per_mm)),
        kSurfaceStepPx / px_per_mm, options_.speckle_max_slope_deg);
  }
  out->fill = fillHoles(&c, rays_, centre_mask, focal, options_.fill);
  if (options_.remove_jump_matches)
    out->jump_points = removeMatchesAtDepthJumps(&c, options_.window / 2 + 1, kSurfaceStepPx, focal);
  out->fill_ms = msSince(t0);
}

StatusOr<std::vector<Reconstructor::PairDepth>> Reconstructor::allPairDepths(
    const views::MultiviewImage& mv, const cv::Mat& centre_grey, std::vector<PairStats>* stats) const {
  // A pair's steps are parallel only in parts (the refinement's passes merge row by row, masks are counted
  // on one core): one pair at a time kept 2 cores about 60 % busy. Side by side, each pair runs on one core
  // (OpenCV runs parallel_for_ nested in another one serially) and the results do not depend on the order.
  const size_t n = pairs_.size();
  std::vector<StatusOr<PairDepth>> results(n, absl::UnknownError("reconstruction: pair not run"));
  stats->assign(n, PairStats{});
  cv::parallel_for_(
      cv::Range(0, static_cast<int>(n)),
      [&](const cv::Range& range) {
        for (int k = range.start; k < range.end; ++k) {
          const Pair& p = pairs_[static_cast<size_t>(k)];
          const std::string where = fmt::format("pair centre–{}", views::viewName(p.view));
          try {
            results[static_cast<size_t>(k)] =
                pairDepth(p, centre_grey, mv.view[static_cast<size_t>(views::viewIndex(p.view))], mv.mask[0],
                          &(*stats)[static_cast<size_t>(k)]);
          } catch (const cv::Exception& e) {
            results[static_cast<size_t>(k)] =
                absl::InternalError(fmt::format("reconstruction, {}: OpenCV failed: {}", where, e.what()));
          } catch (const std::bad_alloc&) {
            results[static_cast<size_t>(k)] =
                absl::ResourceExhaustedError(fmt::format("reconstruction, {}: out of memory", where));
          }
        }
      },
      static_cast<double>(n));
  std::vector<PairDepth> out;
  for (StatusOr<PairDepth>& r : results) {
    if (!r.ok()) return r.status();
    out.push_back(std::move(*r));
  }
  return out;
}

StatusOr<Reconstruction> Reconstructor::reconstruct(const cv::Mat& image) {
  const auto t_total = Clock::now();
  MVHSI_ASSIGN_OR_RETURN(views::MultiviewImage mv, views::splitMultiview(image, rig_.layout));
  const cv::Mat centre_grey = toGrey32(mv.view[0]);
  const cv::Mat centre_mask = mv.mask[0];
  Reconstruction out;
  MVHSI_ASSIGN_OR_RETURN(std::vector<PairDepth> pair_depths, allPairDepths(mv, centre_grey, &out.pairs));
  std::vector<cv::Mat> depth, score;
  std::vector<double> mm_per_px_at_1mm;
  for (PairDepth& pd : pair_depths) {
    depth.push_back(std::move(pd.depth));
    score.push_back(std::move(pd.score));
    mm_per_px_at_1mm.push_back(pd.mm_per_px_at_1mm);
  }

  auto t0 = Clock::now();
  PointCloud& c = out.cloud;
  c.roi = rig_.layout.roi[0];
  c.colour = toColour8(mv.view[0]).clone();
  std::vector<int> used, offered;
  cv::Mat single_pair;
  fuseDepths(depth, score, mm_per_px_at_1mm, rays_, fusion_, &c, &used, &offered, &single_pair);
  for (size_t k = 0; k < out.pairs.size(); ++k)
    out.pairs[k].inlier_fraction = offered[k] ? double(used[k]) / offered[k] : 0;
  out.single_pair = confirmSinglePairPoints(&c, single_pair, depth, score, mm_per_px_at_1mm, rays_, fusion_,
                                            0.5 * (rig_.camera.fx() + rig_.camera.fy()), options_.window,
                                            options_.single_pair);
  out.off_surface_points = removeOffSurfaceMatches(
      &c, mm_per_px_at_1mm, fusion_, 0.5 * (rig_.camera.fx() + rig_.camera.fy()), options_.single_pair);
  out.fuse_ms = msSince(t0);
  cleanUpAndFill(centre_mask, &out);
  out.centre_view = pointShares(c, centre_mask);
  out.target_region = pointShares(c, targetRegion(c, centre_mask));
  computeNormals(&c);
  t0 = Clock::now();
  MeshOptions mo;
  mo.step = options_.mesh_step;
  mo.focal_px = rig_.camera.fx();
  MVHSI_ASSIGN_OR_RETURN(out.mesh, meshFromCloud(c, mo));
  out.mesh_ms = msSince(t0);
  out.pair_depth_mm = std::move(depth);
  out.total_ms = msSince(t_total);
  return out;
}

}  // namespace mvhsi::recon
