// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/surface_snapshot.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/oximetry/render.h"

namespace mvhsi::oximetry {
namespace {

const cv::Vec3b kWhite(255, 255, 255);

struct Mesh {
  std::vector<cv::Vec3f> vertices;
  std::vector<cv::Vec3i> faces;
  std::vector<float> sto2;
};

// An n × n grid over x ∈ [x0, x1], y ∈ [-10, 10] mm, at depth z(x, y), two triangles per cell.
template <typename Z>
void addGrid(Mesh& m, float x0, float x1, int n, float sto2, Z z) {
  const int base = int(m.vertices.size());
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const float x = x0 + (x1 - x0) * float(i) / float(n - 1), y = -10 + 20 * float(j) / float(n - 1);
      m.vertices.emplace_back(x, y, z(x, y));
      m.sto2.push_back(sto2);
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const int a = base + j * n + i;
      m.faces.emplace_back(a, a + n, a + 1);
      m.faces.emplace_back(a + 1, a + n, a + n + 1);
    }
}

cv::Mat render(const Mesh& m, double tilt_deg) {
  return renderSurface(m.vertices, m.faces, m.sto2, fitSnapshotView(m.vertices, 200, 160, tilt_deg));
}

TEST(SurfaceSnapshotTest, PlaneFacingTheViewerShowsItsStO2ColourOnWhite) {
  Mesh m;
  addGrid(m, -10, 10, 21, 0.5f, [](float, float) { return 100.f; });
  const cv::Mat img = render(m, 0);
  ASSERT_EQ(img.size(), cv::Size(200, 160));
  EXPECT_EQ(img.at<cv::Vec3b>(80, 100), sto2Colour(0.5f));  // facing the light: unshaded
  EXPECT_EQ(img.at<cv::Vec3b>(80, 30), sto2Colour(0.5f));
  EXPECT_EQ(img.at<cv::Vec3b>(2, 2), kWhite);  // outside the 144 × 144 px square the plane fits into
  EXPECT_EQ(img.at<cv::Vec3b>(80, 10), kWhite);
  // No holes between the triangles.
  int inside = 0;
  for (int y = 10; y < 150; ++y)
    for (int x = 30; x < 170; ++x) inside += img.at<cv::Vec3b>(y, x) == sto2Colour(0.5f);
  EXPECT_EQ(inside, 140 * 140);
}

TEST(SurfaceSnapshotTest, NearerSurfaceHidesAFartherOneWhateverTheDrawingOrder) {
  Mesh m;
  addGrid(m, -10, 0, 11, 0.1f, [](float, float) { return 100.f; });   // near, left half, drawn first
  addGrid(m, -10, 10, 21, 0.9f, [](float, float) { return 200.f; });  // far, behind all of it
  const cv::Mat img = render(m, 0);
  EXPECT_EQ(img.at<cv::Vec3b>(80, 60), sto2Colour(0.1f));
  EXPECT_EQ(img.at<cv::Vec3b>(80, 140), sto2Colour(0.9f));
  // Seen from the other side the far plane becomes the near one: turned 180°, it hides the other.
  const cv::Mat back = render(m, 180);
  EXPECT_EQ(back.at<cv::Vec3b>(80, 60), sto2Colour(0.9f));
}

TEST(SurfaceSnapshotTest, VerticesWithoutValueAreGrey) {
  Mesh m;
  addGrid(m, -10, 10, 21, std::numeric_limits<float>::quiet_NaN(), [](float, float) { return 100.f; });
  EXPECT_EQ(render(m, 0).at<cv::Vec3b>(80, 100), kNoValueColour);
}

// A hemisphere of radius 10 mm bulging towards the camera, seen 35° obliquely: shaded viridis where it is
// (darker towards its rim), white around it.
TEST(SurfaceSnapshotTest, ObliqueHemisphereIsShadedButKeepsItsHue) {
  Mesh m;
  addGrid(m, -10, 10, 81, 0.7f,
          [](float x, float y) { return 100.f - std::sqrt(std::max(0.f, 100.f - x * x - y * y)); });
  const cv::Mat img = render(m, 35);
  const cv::Vec3d c(sto2Colour(0.7f));
  double brightest = 0, darkest = 1;
  int drawn = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (p == kWhite) continue;
      ++drawn;
      const double k = p[1] / c[1];  // green is viridis' largest channel at 70 %
      for (int ch = 0; ch < 3; ++ch) ASSERT_NEAR(p[ch], k * c[ch], 2.0) << x << "," << y;
      brightest = std::max(brightest, k);
      darkest = std::min(darkest, k);
    }
  EXPECT_GT(drawn, 5000);
  EXPECT_GT(brightest, 0.97);  // somewhere the sphere faces the viewer
  EXPECT_LT(darkest, 0.6);     // its flanks are seen obliquely
  EXPECT_EQ(img.at<cv::Vec3b>(2, 2), kWhite);
}

TEST(SurfaceSnapshotTest, SnapshotAddsTitleAndColourBar) {
  Mesh m;
  addGrid(m, -10, 10, 21, 0.5f, [](float, float) { return 100.f; });
  const SnapshotView v = fitSnapshotView(m.vertices, 200, 160, 0);
  const cv::Mat img = surfaceSnapshot(m.vertices, m.faces, m.sto2, v, "baseline");
  EXPECT_GT(img.cols, 200 + 20);
  EXPECT_GT(img.rows, 160);
  const int strip = img.rows - 160;
  EXPECT_EQ(img.at<cv::Vec3b>(strip + 80, 100), sto2Colour(0.5f));
  int dark = 0;  // the title's ink
  for (int y = 0; y < strip; ++y)
    for (int x = 0; x < 100; ++x) dark += img.at<cv::Vec3b>(y, x)[0] < 100;
  EXPECT_GT(dark, 10);
}

}  // namespace
}  // namespace mvhsi::oximetry
