// SPDX-License-Identifier: Apache-2.0
// Spectral cubes as multi-page TIFFs (one band per page, each page's ImageDescription holding that band's
// metadata as JSON: {"wavelength_nm":…, "fwhm_nm":…, "exposure_s":…, "gain":…}), float result maps (StO2,
// THb) and the planes of capture band frames, through the core's TIFF codec (core/io/tiff.h).
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"
#include "core/io/tiff.h"
#include "core/spectral/cube.h"

namespace mvhsi::spectral {

// How the spectral core writes its TIFFs (bands, cubes, float maps): deflate with the default predictor
// (core/io/tiff.h: readable by every TIFF reader), no Software or Orientation tag.
io::TiffWriteOptions spectralTiffOptions();

// A page as a band plane: CV_8UC1, CV_16UC1 or CV_32FC1, else InvalidArgument naming the file and the page
// (e.g. an RGB image: "3 sample(s)").
StatusOr<cv::Mat> bandPlane(const io::TiffPage& page, const std::filesystem::path& path, size_t index);

// A cube from a multi-page TIFF. Band metadata comes from each page's JSON description; pages without it need
// `wavelengths_nm` (one per page), else InvalidArgument naming the page. 8-bit pages are widened to 16 bit.
StatusOr<SpectralCube> readTiffCube(const std::filesystem::path& path,
                                    const std::vector<double>& wavelengths_nm = {});

// One page per band, 16-bit or float as the cube is, with the band metadata in each description.
Status writeTiffCube(const std::filesystem::path& path, const SpectralCube& cube);

// Mantissa bits a result map keeps (io::TiffWriteOptions::float_mantissa_bits): relative error ≤ 2^-13 ≈
// 1.2e-4, so StO2 (a fraction) is within 1.2e-4, ~600× below its per-pixel noise on the rig (7.8 pp), and
// THb and the residual within 1.2e-4 of their value; the noise below it no longer costs ~30 % of each file.
inline constexpr int kMapMantissaBits = 12;

// Single float32 page (result maps), kept to kMapMantissaBits. NaN is stored as NaN. InvalidArgument unless
// CV_32FC1.
Status writeFloatTiff(const std::filesystem::path& path, const cv::Mat& image,
                      std::string_view description = "");

}  // namespace mvhsi::spectral
