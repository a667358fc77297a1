// SPDX-License-Identifier: Apache-2.0
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/io/tiff.h"
#include "core/spectral/capture_cube.h"
#include "core/spectral/reflectance.h"
#include "core/spectral/tiff_cube.h"
#include "tests/core/spectral/temp_dir.h"

namespace mvhsi::spectral {
namespace {

using mvhsi::testing::TempDir;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

TEST(Tiff, MultiPageCubeRoundTripsWithBandMetadata) {
  TempDir dir;
  std::vector<cv::Mat> planes;
  std::vector<Band> bands;
  for (int b = 0; b < 5; ++b) {
    cv::Mat m(17, 23, CV_16U);
    cv::randu(m, 0, 65535);
    planes.push_back(m);
    bands.push_back({520.0 + 20 * b, 2.0, 0.1 * (b + 1), 1.0});
  }
  auto cube = SpectralCube::create(planes, bands, {"cap-1", "", "ol490", 12}).value();
  ASSERT_TRUE(writeTiffCube(dir / "cube.tiff", cube).ok());
  auto back = readTiffCube(dir / "cube.tiff");
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->bandCount(), 5);
  for (int b = 0; b < 5; ++b) {
    EXPECT_EQ(cv::norm(back->plane(b), planes[b], cv::NORM_INF), 0.0);
    EXPECT_DOUBLE_EQ(back->band(b).wavelength_nm, bands[b].wavelength_nm);
    EXPECT_DOUBLE_EQ(back->band(b).fwhm_nm, 2.0);
    EXPECT_DOUBLE_EQ(back->band(b).exposure_s, bands[b].exposure_s);
  }
  EXPECT_EQ(back->provenance().capture_id, "cap-1");
  EXPECT_EQ(back->provenance().bit_depth, 12);
}

TEST(Tiff, FloatMapKeepsNaNAndPagesWithoutMetadataNeedWavelengths) {
  TempDir dir;
  cv::Mat m(4, 5, CV_32F, cv::Scalar(0.25));
  m.at<float>(1, 2) = std::nanf("");
  ASSERT_TRUE(writeFloatTiff(dir / "map.tif", m, "StO2").ok());
  auto pages = io::readTiffPages(dir / "map.tif");
  ASSERT_TRUE(pages.ok()) << pages.status();
  ASSERT_EQ(pages->size(), 1u);
  EXPECT_EQ(pages->front().description, "StO2");
  EXPECT_TRUE(std::isnan(pages->front().image.at<float>(1, 2)));
  EXPECT_FLOAT_EQ(pages->front().image.at<float>(3, 4), 0.25f);

  auto no_wl = readTiffCube(dir / "map.tif");
  ASSERT_FALSE(no_wl.ok());
  EXPECT_THAT(messageOf(no_wl.status()), HasSubstr("page 0 carries no wavelength"));
  auto given = readTiffCube(dir / "map.tif", {560.0});
  ASSERT_TRUE(given.ok()) << given.status();
  EXPECT_DOUBLE_EQ(given->band(0).wavelength_nm, 560.0);
}

TEST(Tiff, RejectsColourCorruptAndMissingFiles) {
  TempDir dir;
  cv::Mat rgb(8, 8, CV_8UC3, cv::Scalar(1, 2, 3));
  ASSERT_TRUE(cv::imwrite((dir / "rgb.tiff").string(), rgb));
  auto colour = readTiffCube(dir / "rgb.tiff", {560.0});
  ASSERT_FALSE(colour.ok());
  EXPECT_EQ(colour.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(colour.status()), HasSubstr("3 sample(s)"));

  ASSERT_TRUE(writeFileAtomic(dir / "junk.tiff", "II*\0garbage that is not a tiff").ok());
  auto junk = readTiffCube(dir / "junk.tiff");
  ASSERT_FALSE(junk.ok());
  EXPECT_EQ(junk.status().code(), absl::StatusCode::kDataLoss);

  EXPECT_EQ(readTiffCube(dir / "none.tiff").status().code(), absl::StatusCode::kNotFound);
}

// A capture directory laid out as docs/capture-format.md describes, with known reflectance per band.
struct FakeCapture {
  fs::path dir;
  std::vector<double> wl{520, 540, 560, 576, 600};
  std::vector<double> R{0.2, 0.3, 0.25, 0.35, 0.6};
  double t_sample = 0.2, t_white = 0.05;
  double white_frame_gain = 1.0;   // the camera gain the white frames are taken with (the sample's is 1)
  bool record_white_gain = false;  // write white_gain/dark_gain into the manifest (older manifests have none)

  void write(const fs::path& root, const std::string& id, bool with_refs = true,
             const std::string& refs_from = "", const std::string& state = "complete") {
    dir = root / id;
    fs::create_directories(dir / "spectral");
    fs::create_directories(dir / "reference");
    nlohmann::json m = {{"schema", "mvhsi.capture/1"},
                        {"capture_id", id},
                        {"state", state},
                        {"kind", "subject"},
                        {"mode", "lctf"},
                        {"references_from", refs_from},
                        {"bands", nlohmann::json::array()},
                        {"files", nlohmann::json::array()}};
    const double bias = 100.0, rate = 40000.0;
    for (size_t b = 0; b < wl.size(); ++b) {
      const std::string nm = std::to_string(static_cast<int>(wl[b]));
      const std::string band_file = fmt::format("spectral/band_{:02d}_{}nm.tiff", b, nm);
      const std::string white_file = fmt::format("reference/white_{:02d}_{}nm.tiff", b, nm);
      const std::string dark_file = fmt::format("reference/dark_{:02d}_{}nm.tiff", b, nm);
      cv::Mat I(12, 16, CV_16U, cv::Scalar(bias + R[b] / 0.99 * rate * t_sample));
      cv::Mat W(12, 16, CV_16U, cv::Scalar(bias + rate * t_white * white_frame_gain));
      cv::Mat D(12, 16, CV_16U, cv::Scalar(bias));
      EXPECT_TRUE(io::writeTiffPages(dir / band_file, {{I, ""}}).ok());
      nlohmann::json band = {
          {"index", b},  {"wavelength_nm", wl[b]}, {"fwhm_nm", 7.0},   {"exposure_s", t_sample},
          {"gain", 1.0}, {"bit_depth", 12},        {"file", band_file}};
      m["files"].push_back(
          {{"path", band_file}, {"sha256", sha256File(dir / band_file).value()}, {"role", "band"}});
      if (with_refs) {
        const fs::path ref_dir = refs_from.empty() ? dir : root / refs_from;
        if (refs_from.empty()) {
          EXPECT_TRUE(io::writeTiffPages(dir / white_file, {{W, ""}}).ok());
          EXPECT_TRUE(io::writeTiffPages(dir / dark_file, {{D, ""}}).ok());
        }
        band["white"] = white_file;
        band["white_exposure_s"] = t_white;
        band["dark"] = dark_file;
        band["dark_exposure_s"] = t_sample;
        if (record_white_gain) {
          band["white_gain"] = white_frame_gain;
          band["dark_gain"] = 1.0;
        }
      }
      m["bands"].push_back(band);
    }
    EXPECT_TRUE(writeFileAtomic(dir / "manifest.json", m.dump(2)).ok());
  }
};

TEST(Capture, ReadsBandsAndReferencesIntoCubes) {
  TempDir root;
  FakeCapture cap;
  cap.write(root.path(), "20261214T171120Z-3f9a0c");
  CaptureReadOptions opts;
  opts.verify_checksums = true;
  auto c = readCaptureSpectral(cap.dir, opts);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->capture_id, "20261214T171120Z-3f9a0c");
  ASSERT_EQ(c->sample.bandCount(), 5);
  ASSERT_TRUE(c->white && c->dark);
  EXPECT_DOUBLE_EQ(c->sample.band(3).wavelength_nm, 576.0);
  EXPECT_DOUBLE_EQ(c->sample.band(3).fwhm_nm, 7.0);
  EXPECT_DOUBLE_EQ(c->white->band(3).exposure_s, 0.05);
  EXPECT_EQ(c->sample.provenance().bit_depth, 12);
  auto frames = c->calibrationFrames();
  ASSERT_TRUE(frames.ok());
  auto r = computeReflectance(c->sample, *frames);
  ASSERT_TRUE(r.ok()) << r.status();
  // Integer counts: R is exact to the 0.5-count rounding of the sample frame over (W − D)·t_I/t_W = 8000
  // counts.
  for (int b = 0; b < 5; ++b) EXPECT_NEAR(r->reflectance.plane(b).at<float>(5, 5), cap.R[b], 0.5 / 8000.0);
}

// The white tile taken at another camera gain than the sample (the gain was changed between the reference and
// the subject capture): the manifest's white_gain normalises the white to counts per second per unit gain.
TEST(Capture, WhiteTakenAtAnotherGainGivesTheRightReflectance) {
  TempDir root;
  FakeCapture cap;
  cap.white_frame_gain = 1.5;
  cap.record_white_gain = true;
  cap.write(root.path(), "gain");
  auto c = readCaptureSpectral(cap.dir);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_DOUBLE_EQ(c->sample.band(2).gain, 1.0);
  EXPECT_DOUBLE_EQ(c->white->band(2).gain, 1.5);
  EXPECT_DOUBLE_EQ(c->dark->band(2).gain, 1.0);
  auto r = computeReflectance(c->sample, *c->calibrationFrames());
  ASSERT_TRUE(r.ok()) << r.status();
  for (int b = 0; b < 5; ++b) EXPECT_NEAR(r->reflectance.plane(b).at<float>(5, 5), cap.R[b], 0.5 / 8000.0);

  // An older manifest without white_gain keeps the old reading: white taken at the band's gain. Here that is
  // wrong by the gain ratio, which is why the daemon now records it.
  FakeCapture old = cap;
  old.record_white_gain = false;
  old.write(root.path(), "old");
  auto o = readCaptureSpectral(old.dir);
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_DOUBLE_EQ(o->white->band(2).gain, 1.0);
  auto ro = computeReflectance(o->sample, *o->calibrationFrames());
  ASSERT_TRUE(ro.ok()) << ro.status();
  EXPECT_NEAR(ro->reflectance.plane(2).at<float>(5, 5), cap.R[2] / 1.5, 0.5 / 8000.0);
}

TEST(Capture, ReferencesFromAnotherCapture) {
  TempDir root;
  FakeCapture ref, subject;
  ref.write(root.path(), "20261214T170000Z-000001");
  subject.write(root.path(), "20261214T171120Z-3f9a0c", true, "20261214T170000Z-000001");
  auto c = readCaptureSpectral(subject.dir);
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_TRUE(c->white.has_value());
  EXPECT_THAT(c->notes.front(), HasSubstr("20261214T170000Z-000001"));
}

// A reference capture (what the daemon writes for white + dark only): bands have no sample frame.
TEST(Capture, ReferenceCaptureHasWhiteAndDarkOnly) {
  TempDir root;
  FakeCapture cap;
  cap.write(root.path(), "ref");
  auto m = nlohmann::json::parse(readFile(cap.dir / "manifest.json").value());
  m["kind"] = "reference";
  for (auto& b : m["bands"]) b.erase("file");
  ASSERT_TRUE(writeFileAtomic(cap.dir / "manifest.json", m.dump()).ok());
  auto c = readCaptureSpectral(cap.dir);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_TRUE(c->sample.empty());
  ASSERT_TRUE(c->white.has_value());
  EXPECT_EQ(c->white->bandCount(), 5);
  // The same manifest as a subject capture is malformed.
  m["kind"] = "subject";
  ASSERT_TRUE(writeFileAtomic(cap.dir / "manifest.json", m.dump()).ok());
  EXPECT_THAT(messageOf(readCaptureSpectral(cap.dir).status()), HasSubstr("missing 'file'"));
}

TEST(Capture, ClearErrorsForBrokenCaptures) {
  TempDir root;
  FakeCapture cap;
  cap.write(root.path(), "c1", false);
  auto no_white = readCaptureSpectral(cap.dir);
  ASSERT_TRUE(no_white.ok()) << no_white.status();
  auto frames = no_white->calibrationFrames();
  ASSERT_FALSE(frames.ok());
  EXPECT_EQ(frames.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(frames.status()), HasSubstr("no white reference"));

  FakeCapture running;
  running.write(root.path(), "c2", true, "", "in_progress");
  auto r = readCaptureSpectral(running.dir);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);

  FakeCapture missing;
  missing.write(root.path(), "c3");
  fs::remove(missing.dir / "spectral/band_02_560nm.tiff");
  auto m = readCaptureSpectral(missing.dir);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(m.status()), HasSubstr("band_02_560nm.tiff"));

  FakeCapture corrupt;
  corrupt.write(root.path(), "c4");
  cv::Mat other(12, 16, CV_16U, cv::Scalar(7));
  ASSERT_TRUE(io::writeTiffPages(corrupt.dir / "spectral/band_01_540nm.tiff", {{other, ""}}).ok());
  CaptureReadOptions verify;
  verify.verify_checksums = true;
  auto bad = readCaptureSpectral(corrupt.dir, verify);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kDataLoss);

  EXPECT_EQ(readCaptureSpectral(root / "nope").status().code(), absl::StatusCode::kNotFound);
  ASSERT_TRUE(
      writeFileAtomic(cap.dir / "manifest.json", "{\"schema\": \"mvhsi.capture/1\", \"bands\": [}").ok());
  auto malformed = readCaptureSpectral(cap.dir);
  EXPECT_EQ(malformed.status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace mvhsi::spectral
