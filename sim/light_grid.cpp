// SPDX-License-Identifier: Apache-2.0
#include "sim/light_grid.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>

#include "sim/random.h"

namespace mvhsi::sim {

namespace {

// How far apart in unfolded depth two samples on one continuous surface can be: 4 light-grid cells'
// footprint at the sample's depth.
double surfaceReach(const ShadingContext& shading, const Sample& s) {
  return (4.0 * LightGrid::kCell / shading.focalPx()) * std::max(1.0, s.unfolded_z);
}

// Sample `b` (valid) and `a` on one continuous surface: same object, view and face, no depth jump. An
// invalid `a` (object −1) never matches.
bool sameSurface(const Sample& a, const Sample& b, double reach) {
  return a.object == b.object && a.view == b.view && a.hit.back == b.hit.back &&
         std::abs(a.unfolded_z - b.unfolded_z) <= reach;
}

// Interpolation weights over a cell's four nodes (0 1 / 2 3, fractions a, b) from those marked usable:
// bilinear with all four, linear on the triangle of three (exact for linear functions; never extrapolates by
// more than one cell, unlike renormalised bilinear weights); false with fewer.
bool cellWeights(const bool usable[4], double a, double b, double wt[4]) {
  const int count = usable[0] + usable[1] + usable[2] + usable[3];
  if (count == 4) {
    wt[0] = (1 - a) * (1 - b), wt[1] = a * (1 - b), wt[2] = (1 - a) * b, wt[3] = a * b;
    return true;
  }
  if (count != 3) return false;
  int miss = 0;
  while (usable[miss]) ++miss;
  const int o = 3 - miss;            // the corner opposite the missing one (0↔3, 1↔2)
  const int ax = o ^ 1, ay = o ^ 2;  // its neighbours along x and along y
  const double fx = (o & 1) ? 1 - a : a, fy = (o & 2) ? 1 - b : b;
  wt[miss] = 0, wt[o] = 1 - fx - fy, wt[ax] = fx, wt[ay] = fy;
  return true;
}

}  // namespace

void LightGrid::build(int width, int height, const std::function<Sample(double, double)>& trace,
                      const ShadingContext& shading) {
  gw_ = width / kCell + 2;
  gh_ = height / kCell + 2;
  nodes_.assign(size_t(gw_) * gh_, Node{});
  auto node = [&](int i, int j) -> Node& { return nodes_[size_t(j) * gw_ + i]; };
  auto lightNode = [&](Node& n) {
    shading.lightWeights(n.s, n.w, &n.paths);
    // The node's own normal never meets a NaN weight (those face away by more than grazing).
    if (!shading.lightFromWeights(n.s, n.w, &n.e)) n.e = shading.light(n.s);
  };
  // 1. Trace every node, light the even ones exactly.
  cv::parallel_for_(cv::Range(0, gh_), [&](const cv::Range& r) {
    for (int j = r.start; j < r.end; ++j) {
      for (int i = 0; i < gw_; ++i) {
        Node& n = node(i, j);
        n.s = trace(double(i * kCell), double(j * kCell));
        if (n.s.valid() && (i % 2 == 0) && (j % 2 == 0)) lightNode(n);
      }
    }
  });
  // 2. The odd ones: the mean of their two or four even neighbours where that is safe, exact otherwise.
  // Normals within 0.26°: planes and gently curved surfaces only (the pixels' own 2° test covers one cell;
  // over two cells a curved surface's cosine terms would no longer be linear enough).
  constexpr double kSameNormal = 0.99999;
  cv::parallel_for_(cv::Range(0, gh_), [&](const cv::Range& r) {
    for (int j = r.start; j < r.end; ++j) {
      for (int i = 0; i < gw_; ++i) {
        if ((i % 2 == 0) && (j % 2 == 0)) continue;
        Node& n = node(i, j);
        if (!n.s.valid()) continue;
        const int i0 = i & ~1, j0 = j & ~1;
        const int is[2] = {i0, i0 + 2}, js[2] = {j0, j0 + 2};
        const int ni = (i % 2) ? 2 : 1, nj = (j % 2) ? 2 : 1;  // odd along an axis: both neighbours
        const Node* c[4];
        int nc = 0;
        bool ok = i0 + (ni - 1) * 2 < gw_ && j0 + (nj - 1) * 2 < gh_;
        for (int b = 0; ok && b < nj; ++b) {
          for (int a = 0; ok && a < ni; ++a) {
            const Node& m = node(is[a], js[b]);
            c[nc++] = &m;
            ok = m.s.valid() && m.s.object == n.s.object && m.s.view == n.s.view &&
                 m.s.hit.back == n.s.hit.back && m.e.specular == 0.0 &&
                 m.s.hit.n.dot(n.s.hit.n) >= kSameNormal && m.paths.smoothWith(c[0]->paths);
          }
        }
        if (ok) {
          for (int k = 0; k < nc; ++k) {
            n.e.diffuse += c[k]->e.diffuse / nc;
            for (int p = 0; p < LightModel::kMaxPaths; ++p) n.w[p] += c[k]->w[p] / float(nc);
          }
          n.paths = c[0]->paths;
        } else {
          lightNode(n);
        }
      }
    }
  });
  // 3. Cells crossed by a boundary: the corners are not all on one surface (valid, same object, view and
  // face, no depth jump). Their edge midpoints and centre become exact nodes (edges shared by two such
  // cells once).
  const int fw = 2 * gw_ - 1, fh = 2 * gh_ - 1;
  fine_index_.assign(size_t(fw) * fh, -1);
  fine_nodes_.clear();
  auto oneSurface = [&](const Sample& a, const Sample& b) {
    if (a.valid() != b.valid()) return false;
    return !a.valid() || sameSurface(a, b, surfaceReach(shading, a));
  };
  std::vector<std::pair<int, int>> wanted;
  for (int j = 0; j + 1 < gh_; ++j)
    for (int i = 0; i + 1 < gw_; ++i) {
      const Sample& c0 = node(i, j).s;
      if (oneSurface(c0, node(i + 1, j).s) && oneSurface(c0, node(i, j + 1).s) &&
          oneSurface(c0, node(i + 1, j + 1).s))
        continue;
      const int fi = 2 * i, fj = 2 * j;
      for (const auto& [di, dj] : {std::pair{1, 0}, {0, 1}, {1, 1}, {2, 1}, {1, 2}}) {
        int32_t& idx = fine_index_[size_t(fj + dj) * fw + fi + di];
        if (idx >= 0) continue;
        idx = int32_t(wanted.size());
        wanted.emplace_back(fi + di, fj + dj);
      }
    }
  fine_nodes_.resize(wanted.size());
  const double half = 0.5 * kCell;
  cv::parallel_for_(cv::Range(0, int(wanted.size())), [&](const cv::Range& r) {
    for (int k = r.start; k < r.end; ++k) {
      Node& n = fine_nodes_[size_t(k)];
      n.s = trace(wanted[size_t(k)].first * half, wanted[size_t(k)].second * half);
      if (n.s.valid()) lightNode(n);
    }
  });
}

const LightGrid::Node* LightGrid::fineNode(int fi, int fj) const {
  if ((fi & 1) == 0 && (fj & 1) == 0) return &nodes_[size_t(fj / 2) * gw_ + fi / 2];
  const int32_t idx = fine_index_[size_t(fj) * (2 * gw_ - 1) + fi];
  return idx >= 0 ? &fine_nodes_[size_t(idx)] : nullptr;
}

bool LightGrid::interpolate(const Node* const n[4], double a, double b, const Sample& s, double reach,
                            const ShadingContext& shading, Irradiance* out) {
  bool near[4];
  for (int k = 0; k < 4; ++k) near[k] = sameSurface(n[k]->s, s, reach);
  double wt[4];
  bool same_normal[4];
  for (int k = 0; k < 4; ++k) same_normal[k] = near[k] && n[k]->s.hit.n.dot(s.hit.n) >= 0.9994;
  if (cellWeights(same_normal, a, b, wt)) {
    Irradiance e;
    for (int k = 0; k < 4; ++k) {
      e.diffuse += wt[k] * n[k]->e.diffuse;
      e.specular += wt[k] * n[k]->e.specular;
    }
    *out = e;
    return true;
  }
  // The normal varies too fast for the irradiance itself: interpolate the per-path weights of the nodes on
  // the same continuous surface and apply the pixel's own normal.
  if (shading.glossy(s) || !cellWeights(near, a, b, wt)) return false;
  float w[LightModel::kMaxPaths];
  for (int p = 0; p < LightModel::kMaxPaths; ++p) {
    double acc = 0;
    for (int k = 0; k < 4; ++k)
      if (wt[k] != 0) acc += wt[k] * n[k]->w[p];
    w[p] = float(acc);
  }
  return shading.lightFromWeights(s, w, out);
}

Irradiance LightGrid::irradiance(const Sample& s, double u, double v, const ShadingContext& shading) const {
  const int i = std::clamp(int(std::floor(u / kCell)), 0, gw_ - 2);
  const int j = std::clamp(int(std::floor(v / kCell)), 0, gh_ - 2);
  const double a = u / kCell - i, b = v / kCell - j;
  const Node* n[4] = {&nodes_[size_t(j) * gw_ + i], &nodes_[size_t(j) * gw_ + i + 1],
                      &nodes_[size_t(j + 1) * gw_ + i], &nodes_[size_t(j + 1) * gw_ + i + 1]};
  // Nodes on the pixel's own continuous surface: same object, view and face, and no depth jump (the
  // unfolded depth within 4 cells' footprint of the pixel's; laterally a node is within one cell anyway).
  // Without the depth test an object's far side seen past its own limb in the same view — a rod, a
  // finger — could pass the normal test with a node 10 mm deeper and in another light.
  // At grazing view one cell spans more than 10 frontal footprints along the surface: no longer local.
  if (std::abs(s.hit.n.dot(s.dir)) < 0.1) return shading.light(s);
  const double reach = surfaceReach(shading, s);
  Irradiance e;
  if (interpolate(n, a, b, s, reach, shading, &e)) return e;
  // A boundary cell: the sub-cell of its half-pitch lattice around the pixel.
  const int fi = std::clamp(int(std::floor(2.0 * a)), 0, 1) + 2 * i;
  const int fj = std::clamp(int(std::floor(2.0 * b)), 0, 1) + 2 * j;
  const Node* f[4] = {fineNode(fi, fj), fineNode(fi + 1, fj), fineNode(fi, fj + 1), fineNode(fi + 1, fj + 1)};
  if (f[0] && f[1] && f[2] && f[3] &&
      interpolate(f, std::clamp(2.0 * a - (fi - 2 * i), 0.0, 1.0),
                  std::clamp(2.0 * b - (fj - 2 * j), 0.0, 1.0), s, reach, shading, &e))
    return e;
  return shading.light(s);
}

Vec3 supersample(const ShadingContext& shading, const LightGrid& grid, int x, int y,
                 const std::function<Sample(double, double)>& trace) {
  struct Group {
    int object;
    uint8_t view;
    Irradiance e;
  };
  Group groups[16];
  int ng = 0;
  Vec3 acc = Vec3::Zero();
  constexpr int kN = 4;
  for (int b = 0; b < kN; ++b) {
    for (int a = 0; a < kN; ++a) {
      // Stratified jitter (deterministic per pixel): a regular grid would bias silhouette edges by up to
      // 1/8 px in a pattern-dependent way; jitter makes the coverage error zero-mean.
      const uint64_t h = splitmix64((uint64_t(y) << 32 | uint32_t(x)) * 16 + uint64_t(b * kN + a));
      const double ja = double(h & 0xFFFF) / 65536.0, jb = double((h >> 16) & 0xFFFF) / 65536.0;
      const double u = x + (a + ja) / kN - 0.5, v = y + (b + jb) / kN - 0.5;
      const Sample s = trace(u, v);
      if (!s.valid()) continue;
      int g = 0;
      while (g < ng && (groups[g].object != s.object || groups[g].view != s.view)) ++g;
      if (g == ng) groups[ng++] = Group{s.object, s.view, grid.irradiance(s, u, v, shading)};
      acc += shading.radiance(s, groups[g].e, nullptr);
    }
  }
  return acc / double(kN * kN);
}

}  // namespace mvhsi::sim
