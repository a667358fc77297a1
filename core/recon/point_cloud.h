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

struct PointCloud {
  cv::Rect roi;        // the centre view in the full DSLR image
  cv::Mat xyz;         // CV_32FC3, mm; NaN where no point was reconstructed
  cv::Mat normals;     // CV_32FC3, unit, pointing towards the camera; NaN where unknown
  cv::Mat colour;      // CV_8UC3, B,G,R from the centre view
  cv::Mat confidence;  // CV_32F in [0, 1]: mean NCC score of the fused pairs, halved for a single pair
  cv::Mat spread_mm;   // CV_32F: standard deviation of the fused pairs' depths (0 for a single pair)
  cv::Mat pairs;       // CV_8U: number of real–virtual pairs fused into the point (0 = not matched)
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
  cv::Mat depthMm() const;  // CV_32F z, NaN where invalid
  // Adds or replaces a layer; InvalidArgument if it is not CV_32F of the cloud's size or the name is
  // unusable.
  Status setLayer(std::string name, const cv::Mat& values);
  const cv::Mat* layer(std::string_view name) const;
};

// Normals from the organised neighbourhood (central differences over `radius_px`), oriented to the camera.
void computeNormals(PointCloud* cloud, int radius_px = 2);

// The valid points as PLY vertices with colour, normals and the properties confidence, spread_mm, pairs,
// [filled (0/1, only if the cloud has filled points)], u_px, v_px (centre-view pixel) and every extra layer.
io::PlyData cloudToPly(const PointCloud& cloud);

}  // namespace mvhsi::recon
