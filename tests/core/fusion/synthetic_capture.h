// SPDX-License-Identifier: Apache-2.0
// A capture directory (docs/capture-format.md) written from known reflectance planes: 12-bit band frames,
// white and dark references, manifest.json with checksums, optionally a DSLR still.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/io/tiff.h"
#include "core/spectral/tiff_cube.h"

namespace mvhsi::testing {

struct CaptureSpec {
  std::string id = "20261214T171120Z-3f9a0c";
  std::vector<double> wavelengths_nm = {520, 540, 560, 576, 600};
  double fwhm_nm = 7.0;
  std::vector<cv::Mat> reflectance;  // CV_32F per band
  cv::Mat dslr;                      // empty: no DSLR shot
  bool white = true;
};

// Counts: dark 100, white 100 + 3800 at 0.05 s, sample at 0.2 s with the same light: 100 + R/0.99·3800·4,
// saturating at 4095 (12 bit) for R > 0.27: so the sample uses a 4× lower gain instead (gain 0.25).
inline std::filesystem::path writeCapture(const std::filesystem::path& root, const CaptureSpec& spec) {
  namespace fs = std::filesystem;
  const fs::path dir = root / spec.id;
  fs::create_directories(dir / "spectral");
  fs::create_directories(dir / "reference");
  fs::create_directories(dir / "dslr");
  nlohmann::json m = {{"schema", "mvhsi.capture/1"},
                      {"capture_id", spec.id},
                      {"state", "complete"},
                      {"kind", "subject"},
                      {"mode", spec.fwhm_nm > 4 ? "lctf" : "ol490"},
                      {"references_from", ""},
                      {"bands", nlohmann::json::array()},
                      {"files", nlohmann::json::array()}};
  auto add_file = [&](const std::string& rel, const std::string& role) {
    m["files"].push_back({{"path", rel}, {"sha256", sha256File(dir / rel).value()}, {"role", role}});
  };
  for (size_t b = 0; b < spec.wavelengths_nm.size(); ++b) {
    const int nm = static_cast<int>(spec.wavelengths_nm[b]);
    const std::string band = fmt::format("spectral/band_{:02d}_{}nm.tiff", b, nm);
    const std::string white = fmt::format("reference/white_{:02d}_{}nm.tiff", b, nm);
    const std::string dark = fmt::format("reference/dark_{:02d}_{}nm.tiff", b, nm);
    const cv::Mat& R = spec.reflectance[b];
    // Sample: 0.2 s at gain 0.25 collects the same counts per unit reflectance as the white at 0.05 s,
    // gain 1.
    cv::Mat I;
    cv::Mat(100.0 + R / 0.99 * 3800.0).convertTo(I, CV_16U);
    (void)io::writeTiffPages(dir / band, {{I, ""}}, spectral::spectralTiffOptions());
    add_file(band, "band");
    nlohmann::json e = {{"index", b},
                        {"wavelength_nm", spec.wavelengths_nm[b]},
                        {"fwhm_nm", spec.fwhm_nm},
                        {"exposure_s", 0.2},
                        {"gain", 0.25},
                        {"binning", 1},
                        {"bit_depth", 12},
                        {"file", band}};
    if (spec.white) {
      (void)io::writeTiffPages(dir / white, {{cv::Mat(R.size(), CV_16U, cv::Scalar(3900)), ""}},
                               spectral::spectralTiffOptions());
      (void)io::writeTiffPages(dir / dark, {{cv::Mat(R.size(), CV_16U, cv::Scalar(100)), ""}},
                               spectral::spectralTiffOptions());
      add_file(white, "white");
      add_file(dark, "dark");
      e["white"] = white;
      e["white_exposure_s"] = 0.05;
      e["white_gain"] = 1.0;  // the white at unity gain, as the counts above assume
      e["dark"] = dark;
      e["dark_exposure_s"] = 0.2;
      e["dark_gain"] = 0.25;
    }
    m["bands"].push_back(e);
  }
  if (!spec.dslr.empty()) {
    (void)io::writeTiffPages(dir / "dslr/multiview.tiff", {{spec.dslr, ""}}, spectral::spectralTiffOptions());
    m["dslr"] = {{"file", "dslr/multiview.tiff"},
                 {"bit_depth", 8},
                 {"width", spec.dslr.cols},
                 {"height", spec.dslr.rows}};
    add_file("dslr/multiview.tiff", "dslr");
  }
  (void)writeFileAtomic(dir / "manifest.json", m.dump(2));
  return dir;
}

}  // namespace mvhsi::testing
