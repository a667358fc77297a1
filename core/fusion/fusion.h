// SPDX-License-Identifier: Apache-2.0
// Oxygenation on the 3-D surface (paper §2.3 step 3): every reconstructed point (centre camera frame, mm) is
// projected into the DSLR centre view with the centre camera model, taken to the CCD through the inverse of
// the CCD → centre-view registration, and the StO2/THb/residual/quality maps are sampled there. Also the same
// maps resampled into the centre-view grid (2-D overlays) and region statistics inside a polygon.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "core/calib/camera_model.h"
#include "core/io/ply.h"
#include "core/oximetry/oximetry.h"
#include "core/registration/registration.h"

namespace mvhsi::fusion {

// Per-point values, one entry per input point.
struct PointOximetry {
  std::vector<float> sto2;      // fraction 0–1, NaN where the point has no value
  std::vector<float> thb;       // µM·cm, NaN likewise
  std::vector<float> residual;  // relative fit residual, NaN likewise
  std::vector<float> quality;   // spectral::QualityFlag bits (as float for PLY); kQualityOutsideView when the
                                // point does not project onto the CCD image (or lies behind the camera)
  std::vector<cv::Point2f> ccd_px;  // where each point lands on the CCD (NaN when behind the camera)
  size_t valid = 0;                 // points with a StO2 value
};

// Samples the CCD-grid maps at the points, bilinearly. A point's quality is the OR of the flags of the pixels
// its bilinear footprint covers (the neighbours with non-zero weight; kQualityNonFinite for one whose StO2 is
// NaN without a flag), and it has a value only when that is 0: a flagged pixel never contributes to a value,
// and a point with quality 0 always has one. InvalidArgument when the maps are empty or of different sizes.
StatusOr<PointOximetry> sampleAtPoints(const std::vector<cv::Vec3f>& points_mm,
                                       const calib::CameraModel& centre_camera,
                                       const registration::Registration& ccd_to_centre,
                                       const oximetry::OximetryMaps& maps);

// Adds the PLY custom properties sto2, thb, residual and quality (one per vertex).
Status attachToPly(io::PlyData& ply, const PointOximetry& values);

// A copy of `ply` whose vertex colours show StO2 on viridis (oximetry/render.h) (grey where there is none),
// for viewers that only show colours.
io::PlyData colourMapped(const io::PlyData& ply, const PointOximetry& values);

// The maps resampled into the centre-view grid (`centre_size`): NaN / kQualityOutsideView outside the CCD
// image.
oximetry::OximetryMaps mapsInCentreView(const oximetry::OximetryMaps& maps,
                                        const registration::Registration& reg, cv::Size centre_size);

// A picture for reports: StO2 colours blended (alpha) over the centre-view image where StO2 is known.
cv::Mat overlay(const cv::Mat& centre_view_bgr, const cv::Mat& sto2_centre, double alpha = 0.6);

// A region (wound rim, ROI) as a polygon in centre-view pixels or CCD pixels.
struct Region {
  std::string name;
  std::vector<cv::Point2f> polygon;
  bool ccd_frame = false;  // false: centre-view pixels (what a user draws on the DSLR picture)
};

// JSON: {"regions":[{"name":"wound","frame":"centre_view"|"ccd","polygon":[[x,y],…]}, …]} or one such region
// object. InvalidArgument naming the file and field.
StatusOr<std::vector<Region>> readRegions(const std::filesystem::path& path);

struct RegionStats {
  std::string name;
  oximetry::MapSummary pixels;  // over the CCD pixels inside the region
  long long points = 0;         // surface points inside the region (when points are given)
  long long valid_points = 0;
  double mean_sto2_points = std::numeric_limits<double>::quiet_NaN();
  double sd_sto2_points = std::numeric_limits<double>::quiet_NaN();
};

// Statistics inside a region. The polygon is rasterised on the CCD grid (transformed by the inverse
// registration when given in centre-view pixels). When `values`/`centre_px` are given (surface points and
// their centre-view pixels), the per-point statistics are filled too. InvalidArgument for polygons with < 3
// vertices.
StatusOr<RegionStats> regionStats(const Region& region, const oximetry::OximetryMaps& maps,
                                  const registration::Registration& reg,
                                  const PointOximetry* values = nullptr,
                                  const std::vector<cv::Point2f>* centre_px = nullptr);

nlohmann::json regionStatsJson(const RegionStats& stats);

}  // namespace mvhsi::fusion
