// SPDX-License-Identifier: Apache-2.0
#include "core/fusion/fusion.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <tuple>

#include "core/base/atomic_file.h"
#include "core/oximetry/render.h"
#include "core/spectral/reflectance.h"
#include "tests/core/spectral/temp_dir.h"

namespace mvhsi::fusion {
namespace {

using mvhsi::testing::TempDir;
using ::testing::HasSubstr;

calib::CameraModel centreCamera() {
  calib::CameraModel c;
  c.image_size = {640, 480};
  c.K = cv::Matx33d(1200, 0, 319.5, 0, 1200, 239.5, 0, 0, 1);
  c.dist = {-0.05, 0.01, 0.0005, -0.0003, 0.0};  // a real lens: sampling must follow the distorted projection
  return c;
}

// CCD maps of 400×300 whose StO2 is a linear ramp in CCD x (bilinear sampling reproduces it exactly).
oximetry::OximetryMaps rampMaps(cv::Size size = {400, 300}) {
  oximetry::OximetryMaps m;
  m.sto2.create(size, CV_32F);
  m.thb.create(size, CV_32F);
  m.residual = cv::Mat(size, CV_32F, cv::Scalar(0.01));
  m.quality = cv::Mat::zeros(size, CV_8U);
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      m.sto2.at<float>(y, x) = static_cast<float>(x) / (size.width - 1);
      m.thb.at<float>(y, x) = 10.0f + 0.01f * static_cast<float>(y);
    }
  }
  return m;
}

registration::Registration ccdToCentre() {
  registration::Registration r;
  const double a = 3.0 * CV_PI / 180.0, s = 1.35;
  r.moving_to_fixed =
      cv::Matx33d(s * std::cos(a), -s * std::sin(a), 55.0, s * std::sin(a), s * std::cos(a), 20.0, 0, 0, 1);
  return r;
}

TEST(Fusion, SamplesTheMapWhereEachPointProjects) {
  const auto cam = centreCamera();
  const auto reg = ccdToCentre();
  const auto maps = rampMaps();
  // A tilted plane of points in front of the camera, some outside the CCD footprint, one behind the camera.
  std::vector<cv::Vec3f> pts;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 30; ++j) {
      const float x = -30.0f + 1.5f * i, y = -22.0f + 1.5f * j;
      pts.emplace_back(x, y, 150.0f + 0.2f * x);
    }
  }
  pts.emplace_back(0.0f, 0.0f, -10.0f);
  auto v = sampleAtPoints(pts, cam, reg, maps);
  ASSERT_TRUE(v.ok()) << v.status();
  ASSERT_EQ(v->sto2.size(), pts.size());
  size_t inside = 0;
  const cv::Matx33d Hinv = reg.moving_to_fixed.inv();
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    // Independent expectation: OpenCV's own projection, then the inverse registration, then the ramp.
    std::vector<cv::Point2d> px;
    cv::projectPoints(std::vector<cv::Point3d>{cv::Point3d(pts[i][0], pts[i][1], pts[i][2])},
                      cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cam.Kmat(), cam.distMat(), px);
    const cv::Vec3d c = Hinv * cv::Vec3d(px[0].x, px[0].y, 1.0);
    const double cx = c[0] / c[2], cy = c[1] / c[2];
    if (cx >= 0 && cy >= 0 && cx <= 399 && cy <= 299) {
      ++inside;
      // Bilinear on a linear ramp is exact; float storage of the map limits it to ~1e-6.
      ASSERT_NEAR(v->sto2[i], cx / 399.0, 1e-5) << i;
      ASSERT_NEAR(v->thb[i], 10.0 + 0.01 * cy, 1e-4);
      ASSERT_EQ(v->quality[i], 0.0f);
    } else if (cx < -1 || cy < -1 || cx > 400 || cy > 300) {
      ASSERT_TRUE(std::isnan(v->sto2[i]));
      ASSERT_EQ(v->quality[i], static_cast<float>(spectral::kQualityOutsideView));
    }
  }
  EXPECT_GT(inside, 300u);
  EXPECT_EQ(v->valid, inside);
  EXPECT_EQ(v->quality.back(), static_cast<float>(spectral::kQualityOutsideView));  // behind the camera
}

// One saturated pixel at (10, 10) on a 20×20 map. A point gets the flags of every pixel its bilinear value
// would use, and a value only when none is flagged: a point flagged 0 never carries StO2 interpolated next to
// a masked pixel, and a flagged point never carries a value (quality == 0 ⇔ finite StO2).
TEST(Fusion, QualityAndValueComeFromTheSameBilinearFootprint) {
  auto maps = rampMaps({20, 20});
  maps.sto2.at<float>(10, 10) = std::nanf("");
  maps.thb.at<float>(10, 10) = std::nanf("");
  maps.residual.at<float>(10, 10) = std::nanf("");
  maps.quality.at<uint8_t>(10, 10) = spectral::kQualitySaturated;
  registration::Registration identity;
  calib::CameraModel cam;
  cam.image_size = {20, 20};
  cam.K = cv::Matx33d(100, 0, 0, 0, 100, 0, 0, 0, 1);  // pixel = 100·(x/z, y/z)
  auto at = [&](double u, double v) {
    auto r = sampleAtPoints({cv::Vec3f(static_cast<float>(u), static_cast<float>(v), 100.0f)}, cam, identity,
                            maps);
    return std::make_tuple(r->sto2[0], r->thb[0], r->quality[0]);
  };
  const float sat = spectral::kQualitySaturated;
  // Footprints touching (10, 10), whatever its weight: flagged, no value.
  for (const auto& [u, v] : std::vector<std::pair<double, double>>{
           {10.0, 10.0}, {10.2, 10.1}, {10.8, 10.0}, {9.7, 10.0}, {10.3, 10.3}, {10.9, 10.9}, {9.1, 9.1}}) {
    const auto [s, t, q] = at(u, v);
    EXPECT_EQ(q, sat) << u << ", " << v;
    EXPECT_TRUE(std::isnan(s)) << u << ", " << v;
    EXPECT_TRUE(std::isnan(t)) << u << ", " << v;
  }
  // Footprints that do not reach it: good, exact bilinear values of the ramp.
  for (const auto& [u, v] :
       std::vector<std::pair<double, double>>{{11.0, 10.0}, {11.5, 10.5}, {9.0, 9.5}, {10.5, 11.0}}) {
    const auto [s, t, q] = at(u, v);
    EXPECT_EQ(q, 0.0f) << u << ", " << v;
    EXPECT_NEAR(s, u / 19.0, 1e-6) << u << ", " << v;
    EXPECT_NEAR(t, 10.0 + 0.01 * v, 1e-5) << u << ", " << v;
  }
  // A NaN StO2 pixel without a flag counts as non_finite.
  maps.sto2.at<float>(3, 3) = std::nanf("");
  EXPECT_EQ(std::get<2>(at(3.4, 2.6)), static_cast<float>(spectral::kQualityNonFinite));
  // The half-pixel border repeats the edge pixel: a value, like the pixel it is next to.
  EXPECT_NEAR(std::get<0>(at(19.3, 19.3)), 1.0, 1e-6);
  EXPECT_EQ(std::get<2>(at(19.3, 19.3)), 0.0f);
}

TEST(Fusion, PlyPropertiesAndColours) {
  io::PlyData ply;
  ply.positions = {{0, 0, 100}, {1, 0, 100}, {0, 1, 100}};
  ply.faces = {{0, 1, 2}};
  PointOximetry v;
  v.sto2 = {0.0f, 1.0f, std::nanf("")};
  v.thb = {10, 11, std::nanf("")};
  v.residual = {0.01f, 0.02f, std::nanf("")};
  v.quality = {0, 0, 32};
  ASSERT_TRUE(attachToPly(ply, v).ok());
  ASSERT_NE(ply.property("sto2"), nullptr);
  EXPECT_EQ(ply.property("quality")->values[2], 32.0f);
  const auto c = colourMapped(ply, v);
  EXPECT_EQ(c.colors[0], oximetry::sto2Colour(0.0f));  // viridis: dark violet
  EXPECT_EQ(c.colors[1], oximetry::sto2Colour(1.0f));  // yellow
  EXPECT_GT(c.colors[1][2], c.colors[1][0]);
  EXPECT_EQ(c.colors[2], oximetry::kNoValueColour);
  v.sto2.pop_back();
  EXPECT_FALSE(attachToPly(ply, v).ok());
}

TEST(Fusion, RegionStatisticsInBothFrames) {
  // Left half 30 %, right half 80 %.
  oximetry::OximetryMaps m = rampMaps({100, 80});
  m.sto2.colRange(0, 50).setTo(0.3f);
  m.sto2.colRange(50, 100).setTo(0.8f);
  registration::Registration reg;
  reg.moving_to_fixed = cv::Matx33d(2, 0, 10, 0, 2, 10, 0, 0, 1);
  Region left{"left", {{0, 0}, {49, 0}, {49, 79}, {0, 79}}, true};
  auto s = regionStats(left, m, reg);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->pixels.pixels, 50 * 80);
  EXPECT_FLOAT_EQ(static_cast<float>(s->pixels.mean_sto2), 0.3f);
  EXPECT_NEAR(s->pixels.sd_sto2, 0.0, 1e-6);
  // The same region drawn on the centre view (×2 + 10).
  Region drawn{"right", {{110, 10}, {208, 10}, {208, 168}, {110, 168}}, false};
  auto r = regionStats(drawn, m, reg);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->pixels.pixels, 50 * 80);
  EXPECT_FLOAT_EQ(static_cast<float>(r->pixels.mean_sto2), 0.8f);
  EXPECT_FALSE(regionStats({"bad", {{0, 0}, {1, 1}}, true}, m, reg).ok());
}

TEST(Fusion, RegionsFile) {
  TempDir dir;
  ASSERT_TRUE(
      writeFileAtomic(dir / "r.json", R"({"regions":[{"name":"wound","polygon":[[1,2],[30,2],[30,40]]},
      {"name":"rim","frame":"ccd","polygon":[[0,0],[5,0],[5,5],[0,5]]}]})")
          .ok());
  auto r = readRegions(dir / "r.json");
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].name, "wound");
  EXPECT_FALSE((*r)[0].ccd_frame);
  EXPECT_TRUE((*r)[1].ccd_frame);
  ASSERT_TRUE(
      writeFileAtomic(dir / "bad.json", R"({"name":"x","frame":"dslr","polygon":[[1,2],[3,4],[5,6]]})").ok());
  EXPECT_THAT(messageOf(readRegions(dir / "bad.json").status()), HasSubstr("frame is 'dslr'"));
}

TEST(Fusion, CentreViewMapsAndOverlay) {
  const auto maps = rampMaps({100, 80});
  registration::Registration reg;
  reg.moving_to_fixed = cv::Matx33d(1, 0, 20, 0, 1, 10, 0, 0, 1);
  const auto c = mapsInCentreView(maps, reg, {160, 120});
  EXPECT_TRUE(std::isnan(c.sto2.at<float>(5, 5)));
  EXPECT_EQ(c.quality.at<uint8_t>(5, 5), spectral::kQualityOutsideView);
  EXPECT_NEAR(c.sto2.at<float>(10 + 40, 20 + 50), 50.0f / 99.0f, 1e-4);
  const cv::Mat view(120, 160, CV_8UC3, cv::Scalar(200, 200, 200));
  const cv::Mat o = overlay(view, c.sto2);
  EXPECT_EQ(o.at<cv::Vec3b>(5, 5), cv::Vec3b(200, 200, 200));
  EXPECT_NE(o.at<cv::Vec3b>(50, 70), cv::Vec3b(200, 200, 200));
}

}  // namespace
}  // namespace mvhsi::fusion
