// SPDX-License-Identifier: Apache-2.0
// Occlusion kinetics per vertex of the fused surface, over the captures of a run (docs/protocols.md,
// "Report"). A vertex is known across captures by its centre-view pixel (u_px, v_px): the mesh is built on
// the centre camera's pixel grid with a fixed step (core/recon/mesh.h), so on a still subject and a fixed
// rig the vertex at one pixel lies on the same centre-camera ray in every capture. Motion breaks that; the
// protocol's motion suspender is what guards it. The figures are those of kinetics.h, vertex by vertex.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "core/oximetry/kinetics.h"

namespace mvhsi::oximetry {

// A vertex's identity across captures: its centre-view pixel.
constexpr uint32_t vertexKey(uint32_t u_px, uint32_t v_px) { return (u_px << 16) | (v_px & 0xffffu); }

// One capture's surface as the kinetics need it: when (protocol time) and, per vertex, its key and StO2.
struct SurfaceSample {
  double t_s = 0;
  std::vector<uint32_t> keys;   // vertexKey(u_px, v_px), one per vertex
  std::vector<float> sto2_pct;  // one per vertex; NaN where the vertex has no value
};

struct VertexKinetics {
  std::vector<uint32_t> keys;  // the vertices with enough values, ascending
  std::vector<OcclusionKinetics> kinetics;
};

// Kinetics of every vertex that has a finite StO2 in at least `min_samples` of the captures (any order).
// A vertex missing from a capture, or without a value there, simply has no sample at that time.
VertexKinetics vertexKinetics(const std::vector<SurfaceSample>& captures, const OcclusionPhases& phases,
                              int min_samples);

// {"count": vertices, "<figure key>": {"vertices", "median", "p25", "p75", "iqr"} | null} over the vertices
// where the figure is not empty (percentiles by linear interpolation).
nlohmann::json summarise(const VertexKinetics& k);

}  // namespace mvhsi::oximetry
