// SPDX-License-Identifier: Apache-2.0
#include "core/views/rig.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/base/atomic_file.h"
#include "core/base/clock.h"
#include "tests/core/views/synthetic_rig.h"

namespace mvhsi::views {
namespace {

namespace fs = std::filesystem;

Rig makeRig() {
  const auto s = mvhsi::testing::paperRig();
  Rig rig;
  rig.camera = s.camera;
  rig.mirrors = s.mirrors;
  rig.tube = s.tube;
  rig.volume = {160.3, 190.0};
  rig.layout = computeLayout(rig.camera, rig.mirrors, rig.tube);
  return rig;
}

TEST(RigLayoutTest, RaysLandInTheViewsOfThePapersGeometry) {
  const Rig rig = makeRig();
  const auto& L = rig.layout.labels;
  auto at = [&](int x, int y) { return static_cast<int>(L.at<uint8_t>(y, x)); };
  EXPECT_EQ(at(2144, 1424), 0);
  EXPECT_EQ(at(300, 1424), 1);
  EXPECT_EQ(at(4000, 1424), 2);
  EXPECT_EQ(at(2144, 250), 3);
  EXPECT_EQ(at(2144, 2600), 4);
  EXPECT_EQ(at(150, 150), 255);  // beyond the left–top corner line: two bounces
  // The centre view is the far opening (≈ f·35/160.3 = 714.6 px either side of the principal point): its
  // left/right edges are where the far edges of the left/right mirrors project, less the 6 px margin, to the
  // 4 px sampling step.
  auto farEdgeU = [&](const calib::MirrorPlane& m) {
    const double x = (m.distance_mm - m.normal[2] * rig.tube.far_mm) / m.normal[0];  // on the plane at y = 0
    return rig.camera.project(cv::Point3d(x, 0, rig.tube.far_mm)).x;
  };
  const cv::Rect c = rig.layout.roi[0];
  EXPECT_NEAR(c.x, farEdgeU(rig.mirrors[0]) + 6, 4.0);
  EXPECT_NEAR(c.x + c.width - 1, farEdgeU(rig.mirrors[1]) - 6, 4.0);
  EXPECT_NEAR(c.width, 2 * 714.6, 40.0);
  // Top/bottom views are cut by the sensor height.
  EXPECT_EQ(rig.layout.roi[3].y, 0);
  EXPECT_LT(rig.layout.roi[3].height, 760);
}

TEST(RigLayoutTest, AMirrorViewShowsTheReflectedTarget) {
  // A point of the target plane seen through the left mirror appears where the reflected point projects.
  const Rig rig = makeRig();
  int checked = 0;
  for (double x = -30; x <= 30; x += 10)
    for (double y = -30; y <= 30; y += 10) {
      const cv::Point3d X(x, y, 170);
      for (View v : kMirrorViews) {
        const cv::Point2d p = rig.camera.project(rig.mirror(v).reflect(X));
        const cv::Point ip(cvRound(p.x), cvRound(p.y));
        if (!cv::Rect(0, 0, 4288, 2848).contains(ip)) continue;
        const int label = rig.layout.labels.at<uint8_t>(ip);
        if (label == 255) continue;  // margins and corners
        EXPECT_EQ(label, viewIndex(v)) << viewName(v) << " " << X;
        ++checked;
      }
    }
  EXPECT_GT(checked, 100);
}

TEST(RigFileTest, RoundTripAndCorruption) {
  Rig rig = makeRig();
  VirtualClock clock;
  rig.identity = calib::newCalibrationIdentity(clock, "rig");
  const fs::path dir = fs::temp_directory_path() / fmt::format("mvhsi_rigfile_{}", ::getpid());
  fs::create_directories(dir);
  ASSERT_TRUE(writeRig(dir / "rig.yml", &rig).ok());
  auto back = readRig(dir / "rig.yml");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->identity.id, rig.identity.id);
  EXPECT_EQ(back->camera.K, rig.camera.K);
  for (int m = 0; m < 4; ++m) {
    EXPECT_EQ(back->mirrors[m].normal, rig.mirrors[m].normal);
    EXPECT_EQ(back->mirrors[m].distance_mm, rig.mirrors[m].distance_mm);
  }
  EXPECT_EQ(back->layout.roi, rig.layout.roi);
  EXPECT_EQ(cv::countNonZero(back->layout.labels != rig.layout.labels), 0);
  auto infos = writeRigCameraInfos(dir / "rig.yml", *back);
  ASSERT_TRUE(infos.ok()) << infos.status();
  EXPECT_EQ(infos->size(), 5u);
  for (const auto& p : *infos) EXPECT_TRUE(fs::exists(p)) << p;

  auto text = readFile(dir / "rig.yml");
  ASSERT_TRUE(text.ok());
  std::string edited = *text;
  edited.replace(edited.find("distance_mm: 3"), 15, "distance_mm: 4");
  ASSERT_TRUE(writeFileAtomic(dir / "edited.yml", edited).ok());
  EXPECT_EQ(readRig(dir / "edited.yml").status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(readRig(dir / "missing.yml").status().code(), absl::StatusCode::kNotFound);
  // A camera calibration is not a rig.
  calib::MonoCalibration mono;
  mono.camera = rig.camera;
  auto id = calib::newCalibrationIdentity(clock, "camera");
  ASSERT_TRUE(calib::writeCameraCalibration(dir / "camera.yml", mono, &id).ok());
  auto wrong = readRig(dir / "camera.yml");
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kInvalidArgument);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mvhsi::views
