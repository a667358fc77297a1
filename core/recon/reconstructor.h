// SPDX-License-Identifier: Apache-2.0
// Dense 3-D reconstruction from one multiview shot (paper section 2.2.4): for each of the four real–virtual
// pairs, rectify (calib/rectify.h: the centre view is always "left", disparity > 0), match with a
// StereoMatcher over the disparity range of the working volume, and triangulate each centre-view pixel
// along its ray; then fuse the (up to) four depths per pixel — outliers rejected against the median, the
// rest averaged with inverse-variance weights — into an organised cloud, a depth map and a mesh.
#pragma once

#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "core/calib/rectify.h"
#include "core/recon/depth_fusion.h"
#include "core/recon/hole_fill.h"
#include "core/recon/mesh.h"
#include "core/recon/point_cloud.h"
#include "core/recon/single_pair.h"
#include "core/stereo/stereo_matcher.h"
#include "core/stereo/surface_refine.h"
#include "core/views/rig.h"

namespace mvhsi::recon {

struct ReconstructionOptions {
  std::string matcher = "ncc";  // any name of stereo::makeStereoMatcher
  int window = 11;              // matching window side (odd, px)
  double min_score = 0.5;       // NCC below this is no match
  double uniqueness_ratio = 0.0;
  double min_texture = 0.0;
  double z_min_mm = 0, z_max_mm = 0;  // depth range to search; 0/0 = the rig's working volume
  // A match whose disparity is less precise than this (1σ, px; recon/match_precision.h: the window's
  // gradient across the epipolar line against its noise) is not used: with the fusion's 1-px tolerance at
  // ≥ 4σ, the matches kept agree with the truth within it. 0 = keep every match.
  double max_disparity_sigma_px = 0.25;
  // With use_offset_bias the error compared is √(σ_d² + b²), b the bias of a window that matched a lone
  // feature off its centre on a slanted surface (disparityOffsetBias).
  bool use_offset_bias = true;
  // Which pairs' depths are trusted at a pixel (outlier tolerance, slope-aware tolerance, visibility
  // arbitration, min_pairs); its camera centres are taken from the rig.
  FusionOptions fusion;
  // Which points resting on one pair's match are kept (recon/single_pair.h).
  SinglePairOptions single_pair;
  int mesh_step = 1;  // grid step of the mesh (the cloud keeps every pixel)
  // Slanted-window refinement of every pair's disparities (stereo/surface_refine.h: the right image is
  // resampled along the surface predicted by the first pass and matched again over a small residual range),
  // used with the "ncc" matcher; refine.passes = 0 turns it off. It recovers the sloped parts of a surface
  // (beyond ≈ 40° to the line of sight) that fronto-parallel windows lose (docs/reconstruction.md §6).
  stereo::SurfaceRefineOptions refine;
  // Small holes of the fused cloud on a smooth surface are filled from around them (hole_fill.h; the
  // points are flagged `filled`); max_radius_mm = 0 turns it off.
  HoleFillOptions fill;
  // Points within a matching window of a depth jump of the cloud are removed after filling
  // (recon/hole_fill.h: removeMatchesAtDepthJumps).
  bool remove_jump_matches = true;
  // Matched points that look like a silhouette: steeper than this to the line of sight with their window
  // reaching past the cloud's points (removeMatchesAtSilhouettes); 0 = keep them.
  double silhouette_slope_deg = 75;
  // Islands of matched points smaller than this (mm² of surface, pixels converted at the cloud's median
  // depth) are removed as false matches before filling; 0 = keep them. A pixel on a flank at θ to the line of
  // sight counts 1/cos θ of its image area, θ up to speckle_max_slope_deg (0: image area only).
  double speckle_max_area_mm2 = 0.5;
  double speckle_max_slope_deg = 75;
  std::vector<views::View> pairs = {views::View::kLeft, views::View::kRight, views::View::kTop,
                                    views::View::kBottom};
};

struct PairStats {
  views::View view = views::View::kLeft;
  cv::Size rectified_size;
  int min_disparity = 0, num_disparities = 0;
  double baseline_mm = 0;
  double valid_fraction = 0;                  // of the rectified centre view's pixels with a valid disparity
  double centre_coverage = 0;                 // of the centre view's pixels this pair contributed a depth to
  double inlier_fraction = 0;                 // of those, the fraction kept by the fusion
  int refine_added = 0, refine_replaced = 0;  // pixels the slanted-window passes matched / improved
  int imprecise = 0;                          // matches dropped as less precise than max_disparity_sigma_px
  double rectify_ms = 0, match_ms = 0, refine_ms = 0, triangulate_ms = 0;
};

struct Reconstruction {
  PointCloud cloud;
  TriangleMesh mesh;
  std::vector<PairStats> pairs;
  HoleFillStats fill;
  SinglePairStats single_pair;
  int speckle_points = 0;      // matched points removed as small islands
  int off_surface_points = 0;  // matched points removed as off the surface of their neighbours
  int jump_points = 0;         // matched points removed as their window reaches across a depth jump
  int silhouette_points = 0;   // … as they look like a silhouette
  // How the points were obtained over the centre view's valid pixels and over the target region
  // (targetRegion: the reconstructed surface's outline, holes included).
  PointShares centre_view, target_region;
  double fuse_ms = 0, fill_ms = 0, mesh_ms = 0, total_ms = 0;
  // Per pair, the depth (z, mm) each centre pixel got before fusion (NaN where none): for diagnostics and
  // tests of the fusion.
  std::vector<cv::Mat> pair_depth_mm;
};

// Prepared once per rig and option set (rectification maps, ray tables), then used for any number of shots.
class Reconstructor {
 public:
  static StatusOr<std::unique_ptr<Reconstructor>> create(const views::Rig& rig,
                                                         const ReconstructionOptions& options);
  // `image`: the full DSLR multiview image (B,G,R or grey, 8/16 bit), the size the rig was calibrated for.
  StatusOr<Reconstruction> reconstruct(const cv::Mat& image);

  const views::Rig& rig() const { return rig_; }
  const ReconstructionOptions& options() const { return options_; }
  const calib::PairRectification& rectification(views::View v) const;

 private:
  struct Pair {
    views::View view;
    // A matcher of the pair's own: pairs are matched side by side (reconstruct()).
    std::unique_ptr<stereo::StereoMatcher> matcher;
    calib::PairRectification rect;
    cv::Mat lx, ly, rx, ry;         // remap tables into the centre / mirror view images
    cv::Mat left_mask, right_mask;  // rectified valid masks
    cv::Mat centre_to_rect;         // CV_32FC2: rectified left coordinates of every centre-view pixel
  };
  // One pair's depth (z, mm) and NCC score on the centre grid (NaN where none), and 1/(f·B), which makes
  // z²·that the depth step of one pixel of disparity.
  struct PairDepth {
    cv::Mat depth, score;
    double mm_per_px_at_1mm = 0;
  };
  Reconstructor() = default;
  // Rectifies, matches and triangulates one pair; fills `st`.
  StatusOr<PairDepth> pairDepth(const Pair& p, const cv::Mat& centre_grey, const cv::Mat& view,
                                const cv::Mat& centre_mask, PairStats* st) const;
  // pairDepth() of every pair, two or more at a time, each pair's steps on one core; in pairs_' order.
  StatusOr<std::vector<PairDepth>> allPairDepths(const views::MultiviewImage& mv, const cv::Mat& centre_grey,
                                                 std::vector<PairStats>* stats) const;
  // The matcher's disparities (and the slanted-window refinement's) on the rectified pair, masked to the
  // views; sets st's match/refine figures and valid_fraction.
  StatusOr<stereo::DisparityMap> matchPair(const Pair& p, const cv::Mat& L, const cv::Mat& R,
                                           PairStats* st) const;
  // Invalidates disparities whose left or matched right window leaves its view; returns the valid count
  // and sets `inside` to the number of left pixels inside the view.
  static int keepInsideMasks(const Pair& p, cv::Mat* disparity, int* inside);
  // Interpolates the rectified disparities at every centre pixel and triangulates; returns the count.
  int depthOnCentreGrid(const Pair& p, const stereo::DisparityMap& dm, const cv::Mat& centre_mask,
                        cv::Mat* depth, cv::Mat* score) const;
  // Removal of matches across depth jumps and of speckles, then hole filling of the fused cloud (timed as
  // fill_ms).
  void cleanUpAndFill(const cv::Mat& centre_mask, Reconstruction* out) const;
  views::Rig rig_;
  ReconstructionOptions options_;
  std::vector<Pair> pairs_;
  FusionOptions fusion_;  // options_.fusion with the pairs' camera centres
  cv::Mat rays_;          // CV_64FC2 normalised ray of every centre-view pixel
};

}  // namespace mvhsi::recon
