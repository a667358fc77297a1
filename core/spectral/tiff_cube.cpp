// SPDX-License-Identifier: Apache-2.0
#include "core/spectral/tiff_cube.h"

#include <nlohmann/json.hpp>

namespace mvhsi::spectral {

io::TiffWriteOptions spectralTiffOptions() {
  io::TiffWriteOptions o;
  o.compression = io::TiffCompression::kDeflate;
  o.software = "";
  o.orientation_tag = false;
  return o;
}

StatusOr<cv::Mat> bandPlane(const io::TiffPage& page, const std::filesystem::path& path, size_t index) {
  const cv::Mat& m = page.image;
  const int t = m.type();
  if (t != CV_8UC1 && t != CV_16UC1 && t != CV_32FC1) {
    return absl::InvalidArgumentError(
        fmt::format("{}: page {} is {}x{}, {} sample(s) of {} bits ({}); expected one-channel 8/16-bit "
                    "unsigned or 32-bit "
                    "float",
                    path.string(), index, m.cols, m.rows, m.channels(), 8 * m.elemSize1(),
                    m.depth() == CV_32F || m.depth() == CV_64F ? "float" : "integer"));
  }
  return m;
}

namespace {

// The band metadata of a page's JSON description (written by writeTiffCube); false when it has none.
StatusOr<bool> readBandJson(const std::string& description, const std::filesystem::path& path, size_t i,
                            Band& b, CubeProvenance& prov, CubeQuantity& quantity) {
  if (description.empty() || description.front() != '{') return false;
  bool have_wl = false;
  try {
    const auto j = nlohmann::json::parse(description);
    if (j.contains("wavelength_nm")) {
      b.wavelength_nm = j.at("wavelength_nm").get<double>();
      have_wl = true;
    }
    b.fwhm_nm = j.value("fwhm_nm", 0.0);
    b.exposure_s = j.value("exposure_s", 0.0);
    b.gain = j.value("gain", 1.0);
    if (j.contains("capture_id")) prov.capture_id = j.at("capture_id").get<std::string>();
    if (j.contains("mode")) prov.mode = j.at("mode").get<std::string>();
    if (j.contains("bit_depth")) prov.bit_depth = j.at("bit_depth").get<int>();
    if (j.value("quantity", std::string()) == "reflectance") quantity = CubeQuantity::Reflectance;
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(
        fmt::format("{}: page {} description is not valid band JSON ({})", path.string(), i, e.what()));
  }
  return have_wl;
}

}  // namespace

StatusOr<SpectralCube> readTiffCube(const std::filesystem::path& path,
                                    const std::vector<double>& wavelengths_nm) {
  MVHSI_ASSIGN_OR_RETURN(std::vector<io::TiffPage> pages, io::readTiffPages(path));
  if (!wavelengths_nm.empty() && wavelengths_nm.size() != pages.size()) {
    return absl::InvalidArgumentError(fmt::format("{}: {} pages but {} wavelengths given", path.string(),
                                                  pages.size(), wavelengths_nm.size()));
  }
  std::vector<cv::Mat> planes;
  std::vector<Band> bands;
  CubeProvenance prov;
  prov.source = path.string();
  CubeQuantity quantity = CubeQuantity::Counts;
  for (size_t i = 0; i < pages.size(); ++i) {
    MVHSI_ASSIGN_OR_RETURN(cv::Mat img, bandPlane(pages[i], path, i));
    Band b;
    MVHSI_ASSIGN_OR_RETURN(bool have_wl, readBandJson(pages[i].description, path, i, b, prov, quantity));
    if (!wavelengths_nm.empty()) {
      b.wavelength_nm = wavelengths_nm[i];
      have_wl = true;
    }
    if (!have_wl) {
      return absl::InvalidArgumentError(
          fmt::format("{}: page {} carries no wavelength (no JSON description); pass the band wavelengths",
                      path.string(), i));
    }
    if (img.depth() == CV_8U) img.convertTo(img, CV_16U);
    planes.push_back(std::move(img));
    bands.push_back(b);
  }
  // Mixed 16-bit and float pages are not a cube.
  return SpectralCube::create(std::move(planes), std::move(bands), std::move(prov), quantity);
}

Status writeTiffCube(const std::filesystem::path& path, const SpectralCube& cube) {
  std::vector<io::TiffPage> pages;
  for (int b = 0; b < cube.bandCount(); ++b) {
    nlohmann::json j = {
        {"band", b},
        {"wavelength_nm", cube.band(b).wavelength_nm},
        {"fwhm_nm", cube.band(b).fwhm_nm},
        {"exposure_s", cube.band(b).exposure_s},
        {"gain", cube.band(b).gain},
        {"quantity", cube.quantity() == CubeQuantity::Reflectance ? "reflectance" : "counts"}};
    if (!cube.provenance().capture_id.empty()) j["capture_id"] = cube.provenance().capture_id;
    if (!cube.provenance().mode.empty()) j["mode"] = cube.provenance().mode;
    if (cube.provenance().bit_depth > 0) j["bit_depth"] = cube.provenance().bit_depth;
    pages.push_back({cube.plane(b), j.dump()});
  }
  return io::writeTiffPages(path, pages, spectralTiffOptions());
}

Status writeFloatTiff(const std::filesystem::path& path, const cv::Mat& image, std::string_view description) {
  if (image.type() != CV_32FC1) {
    return absl::InvalidArgumentError(fmt::format("{}: float TIFF needs a CV_32FC1 image", path.string()));
  }
  io::TiffWriteOptions options = spectralTiffOptions();
  options.float_mantissa_bits = kMapMantissaBits;
  return io::writeTiffPages(path, {{image, std::string(description)}}, options);
}

}  // namespace mvhsi::spectral
