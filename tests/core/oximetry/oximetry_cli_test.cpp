// SPDX-License-Identifier: Apache-2.0
// `mvhsi oximetry` end to end on ENVI files: counts + white + dark → maps, JSON summary, clear failures.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "core/base/atomic_file.h"
#include "core/io/tiff.h"
#include "core/oximetry/oximetry_run.h"
#include "core/spectral/envi.h"
#include "tests/core/oximetry/forward_model.h"
#include "tests/core/spectral/run_mvhsi.h"
#include "tests/core/spectral/temp_dir.h"

namespace mvhsi::oximetry {
namespace {

using mvhsi::testing::TempDir;
using ::testing::HasSubstr;

mvhsi::testing::CliResult runMvhsi(const std::string& args, const TempDir& dir) {
  return mvhsi::testing::runMvhsi(args, dir.path());
}
namespace fs = std::filesystem;

const std::vector<double> kWl = {520, 540, 560, 576, 600};

// Counts of a 12-bit camera: left half StO2 30 %, right half 80 %, noise free; a saturated pixel; white/dark.
void writeCountsCubes(const TempDir& dir, int W = 40, int H = 20) {
  const auto table = spectral::ExtinctionTable::prahl();
  const mvhsi::testing::ForwardModel fm(kWl, std::vector<double>(5, 7.0), table);
  std::vector<cv::Mat> I, Wh, D;
  for (int k = 0; k < 5; ++k) {
    I.emplace_back(H, W, CV_16U);
    Wh.emplace_back(H, W, CV_16U, cv::Scalar(3900));
    D.emplace_back(H, W, CV_16U, cv::Scalar(100));
  }
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const auto R = fm.reflectance({x < W / 2 ? 0.3 : 0.8, 1e-5, 0.2, 0.0, 0.0});
      for (int k = 0; k < 5; ++k)
        I[k].at<uint16_t>(y, x) = static_cast<uint16_t>(std::lround(100 + R[k] / 0.99 * 3800));
    }
  }
  I[1].at<uint16_t>(2, 3) = 4095;
  std::vector<spectral::Band> bands;
  for (double w : kWl) bands.push_back({w, 7.0, 0.2, 1.0});
  spectral::CubeProvenance prov{"cli-test", "", "lctf", 12};
  ASSERT_TRUE(spectral::writeEnvi(dir / "cube", spectral::SpectralCube::create(I, bands, prov).value()).ok());
  ASSERT_TRUE(
      spectral::writeEnvi(dir / "white", spectral::SpectralCube::create(Wh, bands, prov).value()).ok());
  ASSERT_TRUE(spectral::writeEnvi(dir / "dark", spectral::SpectralCube::create(D, bands, prov).value()).ok());
}

TEST(OximetryCli, CountsWithReferencesGiveMapsAndSummary) {
  TempDir dir;
  writeCountsCubes(dir);
  for (const char* method : {"wide-gap", "unmix"}) {
    // Beer–Lambert test data: the diffusion calibration curve does not apply (--calibration none).
    const auto r = runMvhsi(
        fmt::format("oximetry --cube {} --white {} --dark {} --method {} --calibration none --out {}",
                    (dir / "cube.hdr").string(), (dir / "white.hdr").string(), (dir / "dark.hdr").string(),
                    method, (dir / "out/o").string()),
        dir);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["method"], method);
    EXPECT_EQ(j["capture_id"], "cli-test");
    EXPECT_TRUE(j["calibrated"].get<bool>());
    EXPECT_EQ(j["sto2_calibration"]["name"], "none");
    EXPECT_EQ(j["valid_pixels"].get<long long>(), 40 * 20 - 1);  // the saturated pixel
    EXPECT_EQ(j["quality_counts"]["saturated"].get<long long>(), 1);
    // Half 30 %, half 80 %: mean 55 %. Quantisation of 12-bit counts (±0.5 DN of ~1000) and the 7 nm band
    // nonlinearity (≤ 1 pp) bound the error well inside 2 pp.
    EXPECT_NEAR(j["mean_sto2"].get<double>(), 0.55, 0.02);
    ASSERT_EQ(j["outputs"].size(), 7u);  // sto2, thb, residual, mask, regularised, quality, png
    for (const auto& f : j["outputs"]) EXPECT_TRUE(fs::exists(f.get<std::string>())) << f;
    auto sto2 = io::readTiffPages(dir / "out/o_sto2.tif");
    ASSERT_TRUE(sto2.ok());
    const cv::Mat& m = sto2->front().image;
    EXPECT_TRUE(std::isnan(m.at<float>(2, 3)));
    EXPECT_NEAR(m.at<float>(10, 5), 0.3, 0.02);
    EXPECT_NEAR(m.at<float>(10, 35), 0.8, 0.02);
    const cv::Mat png = cv::imread((dir / "out/o_sto2.png").string());
    EXPECT_FALSE(png.empty());
  }
}

// The shown map's kernel and pixel scale from the command line, stated in the summary; the saturated pixel is
// masked in the mask file and has no value in the regularised map.
TEST(OximetryCli, SigmaAndPixelScaleOptions) {
  TempDir dir;
  writeCountsCubes(dir);
  const auto r = runMvhsi(
      fmt::format("oximetry --cube {} --white {} --dark {} --calibration none --sigma-mm 0.3 --pixel-mm 0.1 "
                  "--out {}",
                  (dir / "cube.hdr").string(), (dir / "white.hdr").string(), (dir / "dark.hdr").string(),
                  (dir / "out/o").string()),
      dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_DOUBLE_EQ(j["regularised"]["sigma_mm"].get<double>(), 0.3);
  EXPECT_DOUBLE_EQ(j["regularised"]["pixel_mm"].get<double>(), 0.1);
  EXPECT_NEAR(j["regularised"]["sigma_px"].get<double>(), 3.0, 1e-12);
  EXPECT_EQ(j["regularised"]["pixel_scale_source"], "--pixel-mm");
  EXPECT_EQ(j["mask_counts"]["saturated"].get<long long>(), 1);
  auto mask = io::readTiffPages(dir / "out/o_mask.tif");
  ASSERT_TRUE(mask.ok()) << mask.status();
  EXPECT_EQ(mask->front().image.at<uint8_t>(2, 3), 2);  // MaskReason::kSaturated
  auto shown = io::readTiffPages(dir / "out/o_sto2_regularised.tif");
  ASSERT_TRUE(shown.ok()) << shown.status();
  EXPECT_TRUE(std::isnan(shown->front().image.at<float>(2, 3)));
  EXPECT_NEAR(shown->front().image.at<float>(10, 5), 0.3, 0.02);
  const auto bad = runMvhsi(fmt::format("oximetry --cube {} --sigma-mm -1 --out {}",
                                        (dir / "cube.hdr").string(), (dir / "out/p").string()),
                            dir);
  EXPECT_EQ(bad.exit_code, 1);
}

TEST(OximetryCli, ClearErrors) {
  TempDir dir;
  writeCountsCubes(dir);
  // Raw counts without a white: refused, not a garbage map.
  auto counts = runMvhsi(
      fmt::format("oximetry --cube {} --out {}", (dir / "cube.hdr").string(), (dir / "x").string()), dir);
  EXPECT_EQ(counts.exit_code, 1);
  EXPECT_THAT(counts.err, HasSubstr("look like raw counts"));

  // Zero white.
  std::vector<cv::Mat> zero(5, cv::Mat(20, 40, CV_16U, cv::Scalar(0)));
  std::vector<spectral::Band> bands;
  for (double w : kWl) bands.push_back({w, 7.0, 0.2, 1.0});
  ASSERT_TRUE(spectral::writeEnvi(dir / "zero", spectral::SpectralCube::create(zero, bands).value()).ok());
  auto z = runMvhsi(fmt::format("oximetry --cube {} --white {} --out {}", (dir / "cube.hdr").string(),
                                (dir / "zero.hdr").string(), (dir / "x").string()),
                    dir);
  EXPECT_EQ(z.exit_code, 1);
  EXPECT_THAT(z.err, HasSubstr("white reference band 0 (520 nm)"));
  EXPECT_FALSE(fs::exists(dir / "x_sto2.tif"));

  // Band-count mismatch.
  std::vector<cv::Mat> four(4, cv::Mat(20, 40, CV_16U, cv::Scalar(3000)));
  bands.pop_back();
  ASSERT_TRUE(spectral::writeEnvi(dir / "four", spectral::SpectralCube::create(four, bands).value()).ok());
  auto m = runMvhsi(fmt::format("oximetry --cube {} --white {} --out {}", (dir / "cube.hdr").string(),
                                (dir / "four.hdr").string(), (dir / "x").string()),
                    dir);
  EXPECT_EQ(m.exit_code, 1);
  EXPECT_THAT(m.err, HasSubstr("has 4 bands, the sample cube has 5"));

  // Malformed header: the key and line are named.
  ASSERT_TRUE(writeFileAtomic(dir / "bad.hdr",
                              "ENVI\nsamples = 40\nlines = 20\nbands = 5\ndata type = 12\n"
                              "wavelength = {520, 540, 560}\n")
                  .ok());
  ASSERT_TRUE(writeFileAtomic(dir / "bad.raw", std::string(40 * 20 * 5 * 2, '\0')).ok());
  auto bad = runMvhsi(
      fmt::format("oximetry --cube {} --out {}", (dir / "bad.hdr").string(), (dir / "x").string()), dir);
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.err, HasSubstr("line 6: key 'wavelength': has 3 values but bands = 5"));

  auto method = runMvhsi(fmt::format("oximetry --cube {} --method sdr --out {}", (dir / "cube.hdr").string(),
                                     (dir / "x").string()),
                         dir);
  EXPECT_EQ(method.exit_code, 1);
  EXPECT_THAT(method.err, HasSubstr("unknown method 'sdr'"));
}

// A foreign float reflectance cube in micrometres, bil, with no FWHM: works, and says FWHM was missing.
TEST(OximetryCli, ForeignReflectanceCube) {
  TempDir dir;
  const auto table = spectral::ExtinctionTable::prahl();
  std::vector<double> wl;
  for (double w = 450; w <= 700; w += 10) wl.push_back(w);
  const mvhsi::testing::ForwardModel fm(wl, std::vector<double>(wl.size(), 0.0), table);
  const int W = 6, H = 4;
  std::string data;
  const auto R = fm.reflectance({0.65, 1e-5, 0.25, 1e-3, 0.0});
  for (int y = 0; y < H; ++y) {
    for (size_t b = 0; b < wl.size(); ++b) {
      for (int x = 0; x < W; ++x) {
        const float v = static_cast<float>(R[b]);
        data.append(reinterpret_cast<const char*>(&v), 4);
      }
    }
  }
  std::string list;
  for (double w : wl) list += (list.empty() ? "" : ", ") + fmt::format("{:.3f}", w / 1000.0);
  ASSERT_TRUE(writeFileAtomic(dir / "f.img", data).ok());
  ASSERT_TRUE(
      writeFileAtomic(dir / "f.hdr", fmt::format("ENVI\nsamples = {}\nlines = {}\nbands = {}\ndata type = 4\n"
                                                 "interleave = bil\nbyte order = 0\nwavelength units = "
                                                 "Micrometers\nwavelength = {{{}}}\n",
                                                 W, H, wl.size(), list))
          .ok());
  auto r = runMvhsi(fmt::format("oximetry --cube {} --method unmix --calibration none --out {}",
                                (dir / "f.hdr").string(), (dir / "f").string()),
                    dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["bands_nm"].size(), 13u);                     // 500..620 every 10 nm
  EXPECT_NEAR(j["median_sto2"].get<double>(), 0.65, 1e-3);  // delta passbands, noise free: exact up to float
  EXPECT_DOUBLE_EQ(j["valid_fraction"].get<double>(), 1.0);
  EXPECT_THAT(j["notes"].dump(), HasSubstr("has no FWHM"));
}

// A 6th band at 650 nm, outside the model's 500–620 nm, saturated everywhere (the lamp's red end, say): the
// fitted bands are fine, so every pixel keeps its StO2; the all-band layer still records the saturation. A
// saturated pixel in a fitted band masks that pixel.
TEST(RunOximetry, SaturatedBandOutsideTheModelMasksNothing) {
  TempDir dir;
  const auto table = spectral::ExtinctionTable::prahl();
  const mvhsi::testing::ForwardModel fm(kWl, std::vector<double>(5, 7.0), table);
  const int W = 8, H = 6;
  const auto R = fm.reflectance({0.7, 1e-5, 0.2, 0.0, 0.0});
  std::vector<cv::Mat> I, Wh, D;
  std::vector<spectral::Band> bands;
  for (int k = 0; k < 6; ++k) {
    const double counts = k < 5 ? std::round(100 + R[static_cast<size_t>(k)] / 0.99 * 3800) : 4095.0;
    I.emplace_back(H, W, CV_16U, cv::Scalar(counts));
    Wh.emplace_back(H, W, CV_16U, cv::Scalar(3900));
    D.emplace_back(H, W, CV_16U, cv::Scalar(100));
    bands.push_back({k < 5 ? kWl[static_cast<size_t>(k)] : 650.0, 7.0, 0.2, 1.0});
  }
  const spectral::CubeProvenance prov{"six-bands", "", "lctf", 12};
  auto write = [&] {
    ASSERT_TRUE(
        spectral::writeEnvi(dir / "cube", spectral::SpectralCube::create(I, bands, prov).value()).ok());
    ASSERT_TRUE(
        spectral::writeEnvi(dir / "white", spectral::SpectralCube::create(Wh, bands, prov).value()).ok());
    ASSERT_TRUE(
        spectral::writeEnvi(dir / "dark", spectral::SpectralCube::create(D, bands, prov).value()).ok());
  };
  write();
  OximetryRequest req;
  req.cube = dir / "cube.hdr";
  req.white = dir / "white.hdr";
  req.dark = dir / "dark.hdr";
  req.diffusion_calibration = false;  // Beer–Lambert data
  auto run = runOximetry(req, table);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_EQ(run->wavelengths_nm.size(), 5u);  // 650 nm is not fitted
  EXPECT_EQ(run->summary.valid_pixels, W * H);
  EXPECT_EQ(cv::countNonZero(run->maps.quality), 0);
  EXPECT_NEAR(run->maps.sto2.at<float>(3, 4), 0.7, 0.02);
  // The full layers stay available: all bands, and band 5 alone.
  EXPECT_EQ(cv::countNonZero(run->reflectance_quality == spectral::kQualitySaturated), W * H);
  ASSERT_EQ(run->band_quality.size(), 6u);
  EXPECT_EQ(cv::countNonZero(run->band_quality[5]), W * H);
  EXPECT_EQ(cv::countNonZero(run->band_quality[1]), 0);

  // Saturated in a fitted band (540 nm) at one pixel: that pixel has no StO2, flagged saturated.
  I[1].at<uint16_t>(2, 3) = 4095;
  write();
  run = runOximetry(req, table);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_EQ(run->summary.valid_pixels, W * H - 1);
  EXPECT_TRUE(std::isnan(run->maps.sto2.at<float>(2, 3)));
  EXPECT_EQ(run->maps.quality.at<uint8_t>(2, 3), spectral::kQualitySaturated);
  EXPECT_EQ(cv::countNonZero(run->maps.quality), 1);
}

// The float maps on disk keep 12 mantissa bits (spectral::kMapMantissaBits): every value within 2^-13 of the
// computed one, so StO2 (≤ 1) is within 1.2e-4, ~600× below the rig's per-pixel noise (7.8 pp). The residual
// map is a diagnostic, written only when asked for.
TEST(RunOximetry, MapsOnDiskKeepTheirStatedPrecision) {
  TempDir dir;
  writeCountsCubes(dir);
  OximetryRequest req;
  req.cube = dir / "cube.hdr";
  req.white = dir / "white.hdr";
  req.dark = dir / "dark.hdr";
  req.diffusion_calibration = false;  // Beer–Lambert data
  req.regularise = true;
  auto run = runOximetry(req, spectral::ExtinctionTable::prahl());
  ASSERT_TRUE(run.ok()) << run.status();
  auto files = writeOximetryOutputs(dir / "o", *run, /*diagnostics=*/false);
  ASSERT_TRUE(files.ok()) << files.status();
  EXPECT_EQ(files->size(), 6u);
  EXPECT_FALSE(fs::exists(dir / "o_residual.tif"));
  auto within = [&](const char* file, const cv::Mat& computed) {
    SCOPED_TRACE(file);
    auto pages = io::readTiffPages(dir / file);
    ASSERT_TRUE(pages.ok()) << pages.status();
    const cv::Mat& stored = pages->front().image;
    ASSERT_EQ(stored.size(), computed.size());
    int finite = 0;
    for (int y = 0; y < stored.rows; ++y)
      for (int x = 0; x < stored.cols; ++x) {
        const float want = computed.at<float>(y, x), got = stored.at<float>(y, x);
        if (std::isnan(want)) {
          EXPECT_TRUE(std::isnan(got));
          continue;
        }
        ++finite;
        EXPECT_LE(std::abs(double(got) - want), std::ldexp(std::abs(double(want)), -13)) << x << "," << y;
      }
    EXPECT_GT(finite, 0);
  };
  within("o_sto2.tif", run->maps.sto2);
  within("o_thb.tif", run->maps.thb);
  within("o_sto2_regularised.tif", run->shown.sto2);
  files = writeOximetryOutputs(dir / "o", *run, /*diagnostics=*/true);
  ASSERT_TRUE(files.ok()) << files.status();
  EXPECT_EQ(files->size(), 7u);
  within("o_residual.tif", run->maps.residual);
}

}  // namespace
}  // namespace mvhsi::oximetry
