// SPDX-License-Identifier: Apache-2.0
// Wound measurement on a triangle mesh (paper section 2.4.2, 3.2), reporting what clinical 3-D wound systems
// report. The rim is a closed outline on the skin, given by the user (3-D points, or centre-view pixels
// looked up on the mesh) or found automatically. Over the rim spans the "lid": the intact skin surface over
// the wound — a quadratic height field over the rim's best plane fitted to the rim and the skin in a ring
// just outside it (so a curved heel keeps its curvature), or a plane through the rim when no skin around it
// was reconstructed. Then, exactly for the piecewise-planar mesh:
//   projected area  area of the rim polygon covered by the mesh, in the rim plane (mm²)
//   surface area    area of the wound-bed mesh inside the rim (mm²); lid area: of the intact skin over it
//   perimeter       length of the rim (mm)
//   depth           lid height minus bed height, along the rim plane's normal: maximum and area mean (mm)
//   volume          ∫ (lid − bed) dA over the rim polygon (mm³; parts above the lid count negative)
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "core/base/status.h"
#include "core/recon/mesh.h"

namespace mvhsi::metrology {

enum class LidModel { kQuadratic, kPlane };

struct WoundOptions {
  LidModel lid = LidModel::kQuadratic;
};

struct WoundMeasurement {
  double projected_area_mm2 = 0;
  double surface_area_mm2 = 0;  // wound bed
  double lid_area_mm2 = 0;      // intact skin over the wound
  double perimeter_mm = 0;
  double max_depth_mm = 0;
  double mean_depth_mm = 0;  // volume / projected area
  double volume_mm3 = 0;
  double rim_polygon_area_mm2 =
      0;                // the rim's own area in its plane (projected area ≤ this; less = mesh holes)
  double coverage = 0;  // projected_area / rim_polygon_area
  // Where the mesh has holes inside the rim (steep walls the matcher lost, highlights), the depth is
  // interpolated harmonically from the covered bed around them and zero at the rim:
  double hole_area_mm2 = 0;     // rim_polygon_area − projected_area
  double hole_volume_mm3 = 0;   // estimated volume over the holes
  double total_volume_mm3 = 0;  // volume_mm3 + hole_volume_mm3: the wound's volume over the whole rim
  // The part of the covered area and volume that lies on points the reconstruction filled rather than
  // matched (mesh property `filled`; triangles weighted by their share of filled vertices), and whether the
  // deepest vertex is filled: with hole_area_mm2, how much of the measurement is interpolated.
  double filled_area_mm2 = 0;
  double filled_volume_mm3 = 0;
  bool deepest_point_filled = false;
  cv::Vec3d plane_normal;  // rim plane normal (towards the camera)
  cv::Point3d plane_centroid;
  cv::Point3d deepest_point;
  LidModel lid = LidModel::kQuadratic;
  double lid_rms_mm = 0;  // how well the lid fits the rim and the skin ring
  std::vector<cv::Point3d> rim;
};

// InvalidArgument for a rim of fewer than 3 points or an empty mesh; FailedPrecondition if the mesh does not
// reach inside the rim.
StatusOr<WoundMeasurement> measureWound(const recon::TriangleMesh& mesh, const std::vector<cv::Point3d>& rim,
                                        const WoundOptions& options = {});

// A rim given as centre-view pixels (u, v): each is replaced by the mesh vertex of that grid pixel (or the
// nearest one). FailedPrecondition if the mesh has no grid positions.
StatusOr<std::vector<cv::Point3d>> rimFromPixels(const recon::TriangleMesh& mesh,
                                                 const std::vector<cv::Point2d>& pixels);

struct AutoRimOptions {
  double threshold_mm =
      0.1;  // depth below the fitted intact skin that counts as wound (also ≥ 5σ of the skin)
  double min_area_mm2 = 4.0;  // smaller depressions are not wounds
  // Optional seed: the wound containing (or nearest to) this point; otherwise the largest.
  bool has_seed = false;
  cv::Point3d seed;
};

// Finds the rim automatically: the intact skin is fitted robustly (quadratic height field, first globally,
// then in a ring around the candidate wound), the wound is the connected region deeper than the threshold,
// and the rim is its outline (one raster cell outside, on the skin). NotFound when no region qualifies.
StatusOr<std::vector<cv::Point3d>> detectWoundRim(const recon::TriangleMesh& mesh,
                                                  const AutoRimOptions& options = {});

}  // namespace mvhsi::metrology
