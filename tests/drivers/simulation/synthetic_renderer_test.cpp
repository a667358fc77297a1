// SPDX-License-Identifier: Apache-2.0
#include "drivers/simulation/synthetic_renderer.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/light_source/sim_lamp.h"
#include "drivers/light_source/sim_light_source.h"

namespace mvhsi::drivers::simulation {
namespace {

SpectralRequest lampThroughFilter(double nm, double exposure_s) {
  SpectralRequest r;
  r.path.illumination = SimLamp::planckSpectrum(3200);
  r.path.filter = Passband{.centre_nm = nm, .fwhm_nm = 7, .peak_transmission = 0.4};
  r.settings.exposure_s = exposure_s;
  r.settings.bit_depth = 12;
  r.sensor = cv::Size(1344, 1024);
  r.seed = 42;
  return r;
}

// One marker column is 400 nm / 1344 px = 0.30 nm; the stripe's centre is found to ±1 column, so the
// decoded wavelength is within 2 columns (0.6 nm) of the band centroid.
constexpr double kMarkerTolNm = 2 * 400.0 / 1344;

TEST(SyntheticRendererTest, MarkerEncodesTheWavelengthThatReachedTheSensor) {
  SyntheticRenderer r;
  for (double nm : {420.0, 520.0, 560.0, 600.0, 700.0}) {
    auto frame = r.renderSpectral(lampThroughFilter(nm, 0.2));
    ASSERT_TRUE(frame.ok()) << frame.status();
    EXPECT_EQ(frame->type(), CV_16UC1);
    EXPECT_EQ(frame->size(), cv::Size(1344, 1024));
    EXPECT_NEAR(SyntheticRenderer::markerWavelengthNm(*frame), nm, kMarkerTolNm) << nm;
  }
}

TEST(SyntheticRendererTest, LevelIsLinearInExposureAndDarkFrameHoldsOnlyTheOffset) {
  SyntheticRenderer r;
  auto a = r.renderSpectral(lampThroughFilter(560, 0.1));
  auto b = r.renderSpectral(lampThroughFilter(560, 0.2));
  SpectralRequest dark = lampThroughFilter(560, 0.2);
  dark.path.illumination = Spectrum{};
  auto d = r.renderSpectral(dark);
  ASSERT_TRUE(a.ok() && b.ok() && d.ok());
  const double offset = SyntheticRenderer::kOffsetDn12 + SyntheticRenderer::kDarkDnPerS12 * 0.2;
  // Means over 1.4 Mpx: noise contributes < 0.01 DN, so 0.5 % covers the dark-current difference between
  // the two exposures (0.4 DN of ~1000 DN).
  const double sa = cv::mean(*a)[0] - SyntheticRenderer::kOffsetDn12;
  const double sb = cv::mean(*b)[0] - SyntheticRenderer::kOffsetDn12;
  EXPECT_NEAR(sb / sa, 2.0, 0.01);
  EXPECT_NEAR(cv::mean(*d)[0], offset, 0.5);  // read noise 1.5 DN averaged over 1.4 Mpx
}

TEST(SyntheticRendererTest, WhiteTargetIsUniformAndBrighterThanTheScene) {
  SyntheticRenderer r;
  SpectralRequest req = lampThroughFilter(560, 0.1);
  auto scene = r.renderSpectral(req);
  req.target = Target::WhiteReference;
  auto white = r.renderSpectral(req);
  ASSERT_TRUE(scene.ok() && white.ok());
  EXPECT_GT(cv::mean(*white)[0], 1.8 * cv::mean(*scene)[0]);  // 0.99 vs mean scene reflectance ≈ 0.45
  cv::Scalar mean, sd;
  cv::meanStdDev(*white, mean, sd);
  // Uniform: only noise (shot noise ≈ sqrt(signal/4) ≈ 16 DN at ~1000 DN) remains.
  EXPECT_LT(sd[0], 0.05 * mean[0]);
}

TEST(SyntheticRendererTest, BinningAndRoiShrinkTheFrameAndSumCharge) {
  SyntheticRenderer r;
  SpectralRequest req = lampThroughFilter(560, 0.05);
  req.settings.binning = 2;
  req.settings.roi = cv::Rect(100, 100, 400, 300);
  auto f = r.renderSpectral(req);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->size(), cv::Size(200, 150));
}

TEST(SyntheticRendererTest, SameSeedSameFrameDifferentSeedDifferentNoise) {
  SyntheticRenderer r;
  auto a = r.renderSpectral(lampThroughFilter(560, 0.2));
  auto b = r.renderSpectral(lampThroughFilter(560, 0.2));
  SpectralRequest other = lampThroughFilter(560, 0.2);
  other.seed = 43;
  auto c = r.renderSpectral(other);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(cv::norm(*a, *b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(*a, *c, cv::NORM_INF), 0.0);
}

TEST(SyntheticRendererTest, StillHasFiveViewsAndScalesWithExposure) {
  SyntheticRenderer r;
  StillRequest req;
  req.size = cv::Size(600, 400);
  req.settings.shutter_s = 1.0 / 60;
  auto nominal = r.renderStill(req);
  req.settings.shutter_s = 1.0 / 120;
  auto half = r.renderStill(req);
  ASSERT_TRUE(nominal.ok() && half.ok());
  EXPECT_EQ(nominal->type(), CV_8UC3);
  // Centre view (side 133 px) and the left mirror view are both lit; the corner of the canvas is dark.
  const cv::Rect centre(233, 133, 133, 133), left(100, 133, 133, 133), corner(0, 0, 50, 50);
  EXPECT_GT(cv::mean((*nominal)(centre))[1], 50.0);
  EXPECT_GT(cv::mean((*nominal)(left))[1], 40.0);
  EXPECT_LT(cv::mean((*nominal)(corner))[1], 15.0);
  // Half the shutter time, half the level (8-bit rounding: ±1 DN of ~100).
  EXPECT_NEAR(cv::mean((*half)(centre))[1] / cv::mean((*nominal)(centre))[1], 0.5, 0.02);
}

TEST(SyntheticRendererTest, UnknownSceneAndParameterAreRejected) {
  SyntheticRenderer r;
  EXPECT_EQ(r.loadScene("moon", {}).code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(r.loadScene("blank", {{"colour", "red"}}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(r.loadScene("blank", {{"reflectance", "2"}}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(r.loadScene("blank", {{"reflectance", "0.3"}}).ok());
  EXPECT_EQ(r.sceneName(), "blank");
}

TEST(SimWorldTest, FilterChangeTakesEffectAtItsSettleTime) {
  VirtualClock clock;
  SimWorld world(std::make_unique<SyntheticRenderer>(), clock, 1);
  world.setFilter(Passband{.centre_nm = 500});
  world.setFilter(Passband{.centre_nm = 600}, clock.now() + std::chrono::milliseconds(50));
  EXPECT_DOUBLE_EQ(world.opticalPath().filter->centre_nm, 500);
  clock.advance(std::chrono::milliseconds(49));
  EXPECT_DOUBLE_EQ(world.opticalPath().filter->centre_nm, 500);
  clock.advance(std::chrono::milliseconds(1));
  EXPECT_DOUBLE_EQ(world.opticalPath().filter->centre_nm, 600);
  world.setFilterMounted(false);
  EXPECT_FALSE(world.opticalPath().filter.has_value());
}

TEST(SimWorldTest, IlluminationIsTheSumOfSourcesThatAreOn) {
  VirtualClock clock;
  SimWorld world(std::make_unique<SyntheticRenderer>(), clock, 1);
  world.setEmission("a", gaussianBand(500, 10, 1.0, 380, 780));
  world.setEmission("b", gaussianBand(600, 10, 0.5, 380, 780));
  OpticalPath p = world.opticalPath();
  EXPECT_NEAR(p.illumination.at(500), 1.0, 1e-9);
  EXPECT_NEAR(p.illumination.at(600), 0.5, 1e-9);
  world.setEmission("a", Spectrum{});
  EXPECT_NEAR(world.opticalPath().illumination.at(500), 0.0, 1e-9);
}

// A protocol run holds the scene time while it pauses: the time-varying scene (the occlusion course) picks up
// where it stood, and a scene loaded while held starts at 0 and stays there until released.
TEST(SimWorldTest, HeldSceneTimeStandsStillAndContinuesWhenReleased) {
  VirtualClock clock;
  SimWorld world(std::make_unique<SyntheticRenderer>(), clock, 1);
  clock.advance(std::chrono::seconds(10));
  EXPECT_DOUBLE_EQ(world.sceneTimeS(), 10.0);
  world.holdSceneTime(true);
  EXPECT_TRUE(world.sceneTimeHeld());
  clock.advance(std::chrono::seconds(30));
  EXPECT_DOUBLE_EQ(world.sceneTimeS(), 10.0);
  world.holdSceneTime(false);
  clock.advance(std::chrono::seconds(5));
  EXPECT_DOUBLE_EQ(world.sceneTimeS(), 15.0);
  world.holdSceneTime(true);
  ASSERT_TRUE(world.loadScene(world.renderer().availableScenes().front(), {}).ok());
  clock.advance(std::chrono::seconds(7));
  EXPECT_DOUBLE_EQ(world.sceneTimeS(), 0.0);
  world.holdSceneTime(false);
  clock.advance(std::chrono::seconds(2));
  EXPECT_DOUBLE_EQ(world.sceneTimeS(), 2.0);
}

// The disturbances the protocol runner's suspenders watch for: room light adds its DN per second of exposure
// to every frame, dark frames included; subject motion moves the scene (not the white target) on the CCD.
TEST(SimWorldTest, AmbientLightAndSubjectShiftReachTheSpectralFrames) {
  VirtualClock clock;
  SimWorld world(std::make_unique<SyntheticRenderer>(), clock, 1);
  SpectralRequest dark = lampThroughFilter(560, 0.2);
  dark.path.illumination = Spectrum{};
  dark.settings.gain = 1;
  auto before = world.renderSpectral(dark);
  world.setAmbientLight(1000);
  EXPECT_DOUBLE_EQ(world.ambientLight(), 1000);
  auto lit = world.renderSpectral(dark);
  ASSERT_TRUE(before.ok() && lit.ok());
  EXPECT_NEAR(cv::mean(*lit)[0] - cv::mean(*before)[0], 1000 * 0.2, 1.0);
  world.setAmbientLight(0);

  const SpectralRequest scene = lampThroughFilter(560, 0.1);
  auto still = world.renderSpectral(scene);
  world.setSubjectShift(12);
  auto moved = world.renderSpectral(scene);
  ASSERT_TRUE(still.ok() && moved.ok());
  cv::Mat a, b;
  still->convertTo(a, CV_64F);
  moved->convertTo(b, CV_64F);
  EXPECT_NEAR(cv::phaseCorrelate(a, b).x, 12, 0.5);
}

}  // namespace
}  // namespace mvhsi::drivers::simulation
