// SPDX-License-Identifier: Apache-2.0
// Ring-light irradiance for every pixel from exact evaluations at a grid of nodes, and the supersampling of
// boundary pixels.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "sim/shading.h"

namespace mvhsi::sim {

// Ring-light irradiance at nodes every `cell` px, interpolated for pixels on the same continuous surface.
// The nodes themselves are evaluated exactly on a grid of twice the pitch; a node between those is their
// mean when they lie on its surface and the same light paths reach all of them fully and unshadowed
// (PathSet::smoothWith), and exact otherwise (tube-edge penumbrae, shadows, specular surfaces, edges).
// Cells that an object or view boundary crosses (their corners not all on one surface) get five more exact
// nodes on a half-pitch lattice, so their pixels interpolate from the sub-cell around them instead of
// being evaluated one by one.
class LightGrid {
 public:
  static constexpr int kCell = 8;
  void build(int width, int height, const std::function<Sample(double, double)>& trace,
             const ShadingContext& shading);
  // Bilinear from the nodes of the pixel's cell that lie on the same surface (same object and view,
  // normals within 2°). Where the normal varies faster (a crater wall), the per-path weights of nodes on
  // the same continuous surface are interpolated instead and combined with the pixel's own normal
  // (the cosine terms are exact; shadows and ring visibility are interpolated). Exact
  // evaluation when fewer than three nodes qualify either way.
  Irradiance irradiance(const Sample& s, double u, double v, const ShadingContext& shading) const;

 private:
  struct Node {
    Sample s;
    Irradiance e;
    PathSet paths;
    float w[LightModel::kMaxPaths] = {};  // per-path weights (LightModel::pathWeights)
  };
  // Interpolation from four corner nodes at fractions a, b (false: fewer than three usable, or the weights
  // of a path the pixel's normal faces are unknown).
  static bool interpolate(const Node* const n[4], double a, double b, const Sample& s, double reach,
                          const ShadingContext& shading, Irradiance* e);
  // Node at half-pitch lattice position (fi, fj): a node of the grid where both are even, else a
  // boundary-cell node (null where none was made).
  const Node* fineNode(int fi, int fj) const;
  int gw_ = 0, gh_ = 0;
  std::vector<Node> nodes_;
  std::vector<int32_t> fine_index_;  // (2·gw − 1) × (2·gh − 1): index into fine_nodes_, −1 for none
  std::vector<Node> fine_nodes_;
};

// 4×4 supersampled radiance of a boundary pixel (object/view edges); lighting once per surface group.
Vec3 supersample(const ShadingContext& shading, const LightGrid& grid, int x, int y,
                 const std::function<Sample(double, double)>& trace);

}  // namespace mvhsi::sim
