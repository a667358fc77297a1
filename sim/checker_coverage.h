// SPDX-License-Identifier: Apache-2.0
// Analytic box-filtering of a checkerboard over a pixel's footprint.
#pragma once

#include <Eigen/Core>

#include "sim/scene.h"

namespace mvhsi::sim {

// Mean reflectance of a checkerboard over one pixel: the pixel square [−½,½]² maps to the surface by the
// affine map uv0 + J·(ξ, η) (J = d(uv)/d(pixel)); the covered areas of the squares are computed exactly by
// polygon clipping when at most one u-line and one v-line cross the pixel, by 8×8 sampling of the same
// affine map otherwise.
double checkerCoverage(const Checker& c, const Vec2& uv0, const Eigen::Matrix2d& jac);

}  // namespace mvhsi::sim
