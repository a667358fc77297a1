// SPDX-License-Identifier: Apache-2.0
#include "core/registration/registration.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "core/base/atomic_file.h"
#include "tests/core/registration/texture.h"
#include "tests/core/spectral/temp_dir.h"

namespace mvhsi::registration {
namespace {

using mvhsi::testing::TempDir;
using mvhsi::testing::texture;
using ::testing::HasSubstr;

cv::Matx33d similarity(double angle_deg, double scale, double tx, double ty, cv::Point2d centre) {
  const double a = angle_deg * CV_PI / 180.0, c = scale * std::cos(a), s = scale * std::sin(a);
  // Rotate/scale about `centre`, then shift.
  return cv::Matx33d(c, -s, centre.x - c * centre.x + s * centre.y + tx,  //
                     s, c, centre.y - s * centre.x - c * centre.y + ty,   //
                     0, 0, 1);
}

// The CCD view (12-bit counts with noise) and the DSLR view (8-bit BGR, other tone curve, warped by H).
struct Pair {
  cv::Mat ccd, dslr;
};

Pair makePair(const cv::Matx33d& H, uint64_t seed, cv::Size ccd_size = {600, 450},
              cv::Size dslr_size = {760, 600}) {
  const cv::Mat t = texture(ccd_size, seed);
  cv::RNG rng(seed + 1);
  Pair p;
  cv::Mat counts = 200.0 + 3500.0 * t;
  cv::Mat n(ccd_size, CV_32F);
  rng.fill(n, cv::RNG::NORMAL, 0.0, 15.0);
  cv::Mat(counts + n).convertTo(p.ccd, CV_16U);
  cv::Mat warped;
  cv::warpPerspective(t, warped, cv::Mat(H), dslr_size, cv::INTER_CUBIC, cv::BORDER_CONSTANT,
                      cv::Scalar(0.5));
  cv::pow(cv::max(warped, 0.0), 0.8, warped);
  cv::Mat noise(dslr_size, CV_32F);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 0.01);
  cv::Mat g8;
  cv::Mat(255.0 * (warped + noise)).convertTo(g8, CV_8U);
  cv::Mat bgr[] = {g8 * 0.8, g8, g8 * 0.9};  // colour tint
  cv::merge(bgr, 3, p.dslr);
  return p;
}

// Largest mapping error over a grid of CCD pixels that land inside the DSLR image.
double maxMappingError(const Registration& r, const cv::Matx33d& truth, cv::Size ccd, cv::Size dslr) {
  Registration t;
  t.moving_to_fixed = truth;
  double worst = 0.0;
  for (int y = 0; y <= 20; ++y) {
    for (int x = 0; x <= 20; ++x) {
      const cv::Point2d p(x * (ccd.width - 1) / 20.0, y * (ccd.height - 1) / 20.0);
      const cv::Point2d q = t.apply(p);
      if (q.x < 0 || q.y < 0 || q.x > dslr.width - 1 || q.y > dslr.height - 1) continue;
      const cv::Point2d e = r.apply(p);
      worst = std::max(worst, std::hypot(e.x - q.x, e.y - q.y));
    }
  }
  return worst;
}

struct WarpCase {
  const char* name;
  TransformModel model;
  double angle_deg, scale, tx, ty, persp;
};

class KnownWarp : public ::testing::TestWithParam<WarpCase> {};

// The issue's acceptance: a known shift/rotation/scale is recovered within 0.5 px everywhere on the image.
TEST_P(KnownWarp, RecoveredWithinHalfPixel) {
  const WarpCase c = GetParam();
  cv::Matx33d H = similarity(c.angle_deg, c.scale, c.tx, c.ty, {300, 225});
  H(2, 0) = c.persp;  // mild keystone for the homography case
  const Pair p = makePair(H, 17);
  RegistrationOptions o;
  o.model = c.model;
  auto r = registerImages(p.ccd, p.dslr, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_GE(r->inliers, 100);
  EXPECT_LT(r->rms_px, 1.0);
  const double worst = maxMappingError(*r, H, p.ccd.size(), p.dslr.size());
  RecordProperty("max_error_px", std::to_string(worst));
  RecordProperty("rms_px", std::to_string(r->rms_px));
  EXPECT_LT(worst, 0.5) << c.name << ": inliers " << r->inliers << ", rms " << r->rms_px;
}

INSTANTIATE_TEST_SUITE_P(
    Warps, KnownWarp,
    ::testing::Values(WarpCase{"shift", TransformModel::Homography, 0.0, 1.0, 37.3, 21.8, 0.0},
                      WarpCase{"rotation_scale", TransformModel::Homography, 6.0, 1.18, 60.2, 80.7, 0.0},
                      WarpCase{"shrink", TransformModel::Similarity, -3.5, 0.85, 120.4, 90.1, 0.0},
                      WarpCase{"affine", TransformModel::Affine, 2.0, 1.07, 45.0, 33.3, 0.0},
                      WarpCase{"keystone", TransformModel::Homography, 1.5, 1.1, 70.0, 60.0, 2e-5}),
    [](const auto& info) { return std::string(info.param.name); });

// SIFT at feature_scale 0.5 skips the doubled first octave (most of the features and the work) and gives
// keypoints back in the images' own pixels, so the warp is recovered as well as at 1 (odd sizes included:
// the resampling rounds them, a mapping at the size ratio is 1 px off at the far edge). Out-of-range scales
// are refused.
TEST(Registration, FeatureScaleTradesFeaturesNotAccuracy) {
  const cv::Size ccd{601, 451}, dslr{781, 587};
  const cv::Matx33d H = similarity(4.0, 1.3, 30.5, 12.25, {300, 225});  // the rig's ~1.3 px per CCD px
  const Pair p = makePair(H, 23, ccd, dslr);
  RegistrationOptions full;
  full.feature_scale = 1.0;
  auto at_full = registerImages(p.ccd, p.dslr, full);
  RegistrationOptions half;
  half.feature_scale = 0.5;
  auto at_half = registerImages(p.ccd, p.dslr, half);
  ASSERT_TRUE(at_full.ok()) << at_full.status();
  ASSERT_TRUE(at_half.ok()) << at_half.status();
  EXPECT_LT(maxMappingError(*at_full, H, ccd, dslr), 0.5);
  EXPECT_LT(maxMappingError(*at_half, H, ccd, dslr), 0.5);
  EXPECT_GE(at_half->inliers, 100);
  EXPECT_LT(2 * at_half->keypoints_moving, at_full->keypoints_moving);
  EXPECT_LT(2 * at_half->keypoints_fixed, at_full->keypoints_fixed);
  RecordProperty("keypoints",
                 fmt::format("scale 1: {}/{}, scale 0.5: {}/{}", at_full->keypoints_moving,
                             at_full->keypoints_fixed, at_half->keypoints_moving, at_half->keypoints_fixed));
  for (const double bad : {-0.5, 1.5, std::nan("")}) {
    RegistrationOptions o;
    o.feature_scale = bad;
    auto r = registerImages(p.ccd, p.dslr, o);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_THAT(messageOf(r.status()), HasSubstr("feature_scale")) << bad;
  }
}

// Automatic: large images (the rig's 1.4 Mpx CCD, 2.0 Mpx centre view) are halved, small ones (a
// half-resolution rig) keep SIFT's doubled octave; a scale that is set wins.
TEST(Registration, AutomaticFeatureScaleHalvesOnlyLargeImages) {
  const RegistrationOptions automatic;
  EXPECT_EQ(featureScaleFor({1344, 1024}, automatic), 0.5);
  EXPECT_EQ(featureScaleFor({1412, 1408}, automatic), 0.5);
  EXPECT_EQ(featureScaleFor({672, 512}, automatic), 1.0);
  EXPECT_EQ(featureScaleFor({706, 704}, automatic), 1.0);
  RegistrationOptions set;
  set.feature_scale = 0.75;
  EXPECT_EQ(featureScaleFor({1344, 1024}, set), 0.75);
  EXPECT_EQ(featureScaleFor({672, 512}, set), 0.75);
}

TEST(Registration, FailsClearlyWithoutCommonContent) {
  const cv::Mat a = texture({400, 300}, 1), b = texture({400, 300}, 2);
  cv::Mat a16;
  cv::Mat(a * 4000.0).convertTo(a16, CV_16U);
  auto unrelated = registerImages(a16, b);
  ASSERT_FALSE(unrelated.ok());
  EXPECT_EQ(unrelated.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(unrelated.status()), HasSubstr("registration:"));

  const cv::Mat flat(300, 400, CV_16U, cv::Scalar(1000));
  auto none = registerImages(flat, b);
  ASSERT_FALSE(none.ok());
  EXPECT_THAT(messageOf(none.status()), HasSubstr("found 0 SIFT features in the CCD image"));

  EXPECT_EQ(registerImages(cv::Mat(), b).status().code(), absl::StatusCode::kInvalidArgument);
  RegistrationOptions too_few;
  too_few.min_inliers = 2;
  EXPECT_EQ(registerImages(a16, b, too_few).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(Registration, StoredTransformsRoundTrip) {
  TempDir dir;
  Registration r;
  r.moving_to_fixed = similarity(3.0, 1.1, 10.0, -4.0, {0, 0});
  r.moving_to_fixed(2, 1) = 1e-5;
  r.model = TransformModel::Homography;
  r.inliers = 321;
  r.rms_px = 0.21;
  ASSERT_TRUE(saveRegistration(dir / "reg.json", r).ok());
  auto back = loadRegistration(dir / "reg.json");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_LT(cv::norm(back->moving_to_fixed - r.moving_to_fixed), 1e-12);
  EXPECT_EQ(back->inliers, 321);

  // From a rig calibration (OpenCV YAML) that carries the CCD → centre-view matrix.
  cv::FileStorage fs((dir / "rig.yml").string(), cv::FileStorage::WRITE);
  fs << "ccd_to_centre_homography" << cv::Mat(r.moving_to_fixed * 2.0);  // scale-free: normalised on load
  fs.release();
  auto rig = loadRegistration(dir / "rig.yml");
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_LT(cv::norm(rig->moving_to_fixed - r.moving_to_fixed), 1e-12);

  ASSERT_TRUE(writeFileAtomic(dir / "other.yml", "%YAML:1.0\n---\nfoo: 1\n").ok());
  auto missing = loadRegistration(dir / "other.yml");
  EXPECT_THAT(messageOf(missing.status()), HasSubstr("ccd_to_centre_homography"));
  EXPECT_EQ(loadRegistration(dir / "none.json").status().code(), absl::StatusCode::kNotFound);
}

// Stored transforms come from disk: damaged ones are refused with what is wrong, never crash or hang the
// reader (OpenCV's YAML parser crashes on NUL bytes and XML, and loops on a dedent below the first key).
TEST(Registration, DamagedStoredTransformsAreRefusedWithTheReason) {
  TempDir dir;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {std::string("%YAML:1.0\n---\nccd_to_centre_homography: 1\0\n", 42), "is NUL"},
      {"<?xml vern=", "an XML registration file"},
      {"%YAML:1.0\n a: []\ns: -\n", "the first key is indented"},
      {R"({"schema": "mvhsi.registration/1", "moving_to_fixed": [[1,0,0],[0,1,0],[0,0,1]], "inliers": 1e60})",
       "'inliers' must be a whole number"},
      {R"({"schema": "mvhsi.registration/1", "moving_to_fixed": [[1,0,0],[0,1,0],[0,0,1]],
          "fixed_size": [2000000000, 2]})",
       "'fixed_size[0]' must be a whole number from 0 to 65536"},
      {R"({"schema": "mvhsi.registration/1", "moving_to_fixed": [[1,0,0],[0,1,0],[0,0,1]],
          "moving_size": "big"})",
       "'moving_size' must be [width, height]"},
  };
  for (const auto& [text, reason] : cases) {
    ASSERT_TRUE(writeFileAtomic(dir / "reg.yml", text).ok());
    auto r = loadRegistration(dir / "reg.yml");
    EXPECT_FALSE(r.ok()) << text;
    EXPECT_THAT(messageOf(r.status()), HasSubstr(reason)) << text;
  }
}

TEST(Registration, WarpsMapsIntoTheFixedGrid) {
  Registration r;
  r.moving_to_fixed = cv::Matx33d(1, 0, 10, 0, 1, 5, 0, 0, 1);  // shift by (10, 5)
  cv::Mat sto2(20, 30, CV_32F, cv::Scalar(0.7));
  sto2.at<float>(8, 12) = std::nanf("");
  cv::Mat q(20, 30, CV_8U, cv::Scalar(0));
  q.at<uint8_t>(3, 4) = 4;
  const cv::Mat w = warpToFixed(sto2, r, {50, 40});
  EXPECT_FLOAT_EQ(w.at<float>(5 + 2, 10 + 2), 0.7f);
  EXPECT_TRUE(std::isnan(w.at<float>(2, 2)));            // outside the CCD image
  EXPECT_TRUE(std::isnan(w.at<float>(8 + 5, 12 + 10)));  // the masked pixel stays masked
  const cv::Mat wq = warpToFixed(q, r, {50, 40}, 32);
  EXPECT_EQ(wq.at<uint8_t>(3 + 5, 4 + 10), 4);
  EXPECT_EQ(wq.at<uint8_t>(0, 0), 32);
}

}  // namespace
}  // namespace mvhsi::registration
