// SPDX-License-Identifier: Apache-2.0
// Triangle mesh of a reconstruction, built on the organised cloud's grid: vertices are valid cloud points
// (every `step` pixels), each grid cell with valid corners gives two triangles unless an edge jumps in
// depth (an occlusion boundary, not surface). Every vertex remembers its cloud pixel, so layers defined on
// the centre view (StO2, …) become per-vertex values by lookup.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "core/base/status.h"
#include "core/io/ply.h"
#include "core/recon/point_cloud.h"

namespace mvhsi::recon {

struct TriangleMesh {
  std::vector<cv::Vec3f> vertices;  // mm, centre camera frame
  std::vector<cv::Vec3f> normals;   // unit, towards the camera (may be empty)
  std::vector<cv::Vec3b> colours;   // B,G,R (may be empty)
  std::vector<cv::Vec3i> faces;     // counter-clockwise seen from the camera
  std::vector<cv::Point> grid;      // cloud pixel of each vertex
  // Per-vertex values: confidence, spread_mm (float), pairs, filled, surface_quality (uchar in the PLY; as in
  // the cloud), layers.
  std::vector<io::PlyProperty> properties;

  // Adds per-vertex values looked up from a CV_32F layer on the cloud grid (e.g. StO2).
  Status attachLayer(std::string name, const cv::Mat& layer);
  double surfaceAreaMm2() const;
};

struct MeshOptions {
  int step = 1;  // grid step in pixels (2 = a quarter of the vertices)
  // An edge longer than this many times the local sampling distance (step · z / f) is a depth jump. 10
  // keeps surfaces up to ~84° from facing the camera.
  double max_edge_factor = 10.0;
  double focal_px = 0;  // centre camera focal length (for the sampling distance); required
};

StatusOr<TriangleMesh> meshFromCloud(const PointCloud& cloud, const MeshOptions& options);

io::PlyData meshToPly(const TriangleMesh& mesh);
// A mesh from a PLY file (faces required); properties are kept, the grid is empty.
StatusOr<TriangleMesh> meshFromPly(const io::PlyData& ply);

}  // namespace mvhsi::recon
