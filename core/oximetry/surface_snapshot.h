// SPDX-License-Identifier: Apache-2.0
// Pictures of a fused surface coloured by StO2, for reports: the mesh seen obliquely (turned about the
// centre camera's horizontal axis, so its relief shows in a flat picture), orthographic, z-buffered,
// Lambert-shaded by its face normals with the light at the viewer (shading keeps the hue: a darker viridis
// colour still reads as the same StO2). Colours are render.h's: viridis, grey where a vertex has no value;
// the background is white, a colour neither takes.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/oximetry/render.h"

namespace mvhsi::oximetry {

struct SnapshotView {
  int width_px = 720, height_px = 540;  // the picture, without title and colour bar
  double tilt_deg = 35;                 // about the camera's x axis; 0 looks along the centre camera
  cv::Vec2d centre_mm;                  // turned frame (x, y) at the picture's centre
  double px_per_mm = 1;
};

// A view that fits the finite `vertices` into the picture with a 5 % margin on each side. Snapshots of one
// run share a view, so they compare at the same framing.
SnapshotView fitSnapshotView(const std::vector<cv::Vec3f>& vertices, int width_px = 720, int height_px = 540,
                             double tilt_deg = 35);

// The picture (CV_8UC3 BGR): `sto2` holds one fraction per vertex (NaN: no value), interpolated across
// each triangle when its three corners have one, else the nearest corner's.
cv::Mat renderSurface(const std::vector<cv::Vec3f>& vertices, const std::vector<cv::Vec3i>& faces,
                      const std::vector<float>& sto2, const SnapshotView& view);

// renderSurface with `title` above it and the colour bar of `scale` on its right; `values` are fractions
// of the way from scale.lo to scale.hi (for StO2, the default scale, the StO2 fraction).
cv::Mat surfaceSnapshot(const std::vector<cv::Vec3f>& vertices, const std::vector<cv::Vec3i>& faces,
                        const std::vector<float>& values, const SnapshotView& view, const std::string& title,
                        const ColourScale& scale = {});

}  // namespace mvhsi::oximetry
