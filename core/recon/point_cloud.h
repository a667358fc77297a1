// SPDX-License-Identifier: Apache-2.0
// The organised point cloud of one reconstruction: one 3-D point per pixel of the centre view (the real
// camera), in the centre camera's frame (x right, y down, z forward, mm). Every layer is a cv::Mat on that
// grid, so per-pixel data from other modalities (StO2 warped onto the centre view) attaches by pixel:
// cloud pixel (u, v) is DSLR image pixel (u + roi.x, v + roi.y).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/base/status.h"
#include "core/io/ply.h"

namespace mvhsi::recon {

// The levels of PointCloud::surfaceQuality, ordered by the evidence behind a point: "at least kTwoPairs"
// keeps only points on which two or more pairs agree.
enum SurfaceQuality : uint8_t {
  kNoPoint = 0,
  kFilled = 1,    // interpolated over a hole from the matched surface around it
  kOnePair = 2,   // one pair's match, kept by the single-pair evidence rule (docs/reconstruction.md §3)
  kTwoPairs = 3,  // 3, 4, 5: two, three, four pairs agreeing
};

struct PointCloud {
  cv::Rect roi;        // the centre view in the full DSLR image
  cv::Mat xyz;         // CV_32FC3, mm; NaN where no point was reconstructed
  cv::Mat normals;     // CV_32FC3, unit, pointing towards the camera; NaN where unknown
  cv::Mat colour;      // CV_8UC3, B,G,R from the centre view
  cv::Mat confidence;  // CV_32F in [0, 1]: mean NCC score of the fused pairs, halved for a single pair
  cv::Mat spread_mm;   // CV_32F: standard deviation of the fused pairs' depths (0 for a single pair)
  cv::Mat pairs;  // CV_8U: number of agreeing real–virtual pairs fused into the point (0 = not matched)
  // CV_8U, 255 where the depth was interpolated over a small hole from the matched surface around it
  // (recon/hole_fill.h; pairs is 0 there); empty when nothing was filled.
  cv::Mat filled;
  // Further CV_32F layers on the same grid (e.g. "sto2"), written as PLY properties of that name.
  std::vector<std::pair<std::string, cv::Mat>> layers;

  cv::Size size() const { return xyz.size(); }
  // A point exists: matched by at least one pair, or filled.
  bool valid(int u, int v) const {
    return pairs.at<uint8_t>(v, u) > 0 || (!filled.empty() && filled.at<uint8_t>(v, u));
  }
  int validCount() const;
  int matchedCount() const;  // points with pairs ≥ 1
  int filledCount() const;
  cv::Mat depthMm() const;  // CV_32F z, NaN where invalid
  // How each point was obtained, as one number to threshold (CV_8U, SurfaceQuality levels).
  cv::Mat surfaceQuality() const;
  // Adds or replaces a layer; InvalidArgument if it is not CV_32F of the cloud's size or the name is
  // unusable.
  Status setLayer(std::string name, const cv::Mat& values);
  const cv::Mat* layer(std::string_view name) const;
};

// How the points of a region of the cloud's grid were obtained, as shares of the region's pixels (the rest
// has no point).
struct PointShares {
  int pixels = 0;
  double matched = 0;      // matched by one or more agreeing pairs
  double single_pair = 0;  // of those, by one pair
  double filled = 0;       // interpolated over holes
};
// `region`: CV_8U on the cloud's grid.
PointShares pointShares(const PointCloud& cloud, const cv::Mat& region);

// The target's part of `view_mask` (CV_8U on the cloud's grid): the largest 8-connected region of points
// (matched or filled), with the holes it encloses (pixels without a point that do not reach the view's
// edge), so its shares say how much of the target was matched, filled and lost.
cv::Mat targetRegion(const PointCloud& cloud, const cv::Mat& view_mask);

// Normals from the organised neighbourhood (central differences over `radius_px`), oriented to the camera.
void computeNormals(PointCloud* cloud, int radius_px = 2);

// The valid points as PLY vertices with colour, normals and the properties confidence, spread_mm, pairs,
// filled (0/1), surface_quality (SurfaceQuality), u_px, v_px (centre-view pixel) and every extra layer.
io::PlyData cloudToPly(const PointCloud& cloud);

}  // namespace mvhsi::recon
