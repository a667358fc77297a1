// SPDX-License-Identifier: Apache-2.0
// reconstructCapture and `mvhsi reconstruct` on a capture directory made by hand.
#include "core/recon/capture.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/io/json.h"
#include "core/io/ply.h"
#include "core/io/tiff.h"
#include "tests/core/calib/test_paths.h"
#include "tests/core/recon/synthetic_scene.h"

namespace mvhsi::recon {
namespace {

namespace fs = std::filesystem;

class CaptureTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    rig_ = new views::Rig(mvhsi::testing::rigOf(mvhsi::testing::scaledPaperRig(4.0), 160.3, 185.0));
    VirtualClock clock;
    rig_->identity = calib::newCalibrationIdentity(clock, "rig");
    mvhsi::testing::PlaneSurface plane(cv::Vec3d(0.03, -0.02, 1.0), 172.0);
    image_ = new cv::Mat(mvhsi::testing::renderMultiview(*rig_, plane, 1.5, 9, 2));
  }
  static void TearDownTestSuite() {
    delete rig_;
    delete image_;
  }
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("mvhsi_capture_{}_{}", ::getpid(), counter_++);
    fs::create_directories(dir_ / "cap" / "dslr");
  }
  void TearDown() override { fs::remove_all(dir_); }

  void writeCapture(const std::string& state, const cv::Mat& image) {
    nlohmann::json m = {{"schema", "mvhsi.capture/1"},
                        {"capture_id", "20261214T171120Z-3f9a0c"},
                        {"state", state},
                        {"rig", {{"calibration", {{"id", rig_->identity.id}, {"sha256", "x"}}}}},
                        {"dslr", {{"file", "dslr/multiview.tiff"}, {"bit_depth", 8}}}};
    ASSERT_TRUE(io::writeJson(dir_ / "cap" / "manifest.json", m).ok());
    if (!image.empty()) {
      ASSERT_TRUE(io::writeTiff(dir_ / "cap" / "dslr" / "multiview.tiff", image).ok());
    }
  }

  static views::Rig* rig_;
  static cv::Mat* image_;
  static int counter_;
  fs::path dir_;
  VirtualClock clock_;
};
views::Rig* CaptureTest::rig_ = nullptr;
cv::Mat* CaptureTest::image_ = nullptr;
int CaptureTest::counter_ = 0;

TEST_F(CaptureTest, WritesDepthCloudMeshAndResults) {
  writeCapture("complete", *image_);
  ReconstructionOptions o;
  o.mesh_step = 2;
  auto j = reconstructCapture(dir_ / "cap", *rig_, o, dir_ / "out", clock_);
  ASSERT_TRUE(j.ok()) << j.status();
  EXPECT_EQ((*j)["schema"], "mvhsi.reconstruction/1");
  EXPECT_EQ((*j)["capture_id"], "20261214T171120Z-3f9a0c");
  EXPECT_EQ((*j)["rig"]["id"], rig_->identity.id);
  EXPECT_TRUE((*j)["warnings"].empty());
  EXPECT_GT((*j)["cloud"]["coverage"].get<double>(), 0.9);
  EXPECT_EQ((*j)["pairs"].size(), 4u);
  for (const auto& f : (*j)["files"]) {
    const fs::path p = dir_ / "out" / f["path"].get<std::string>();
    ASSERT_TRUE(fs::exists(p)) << p;
    EXPECT_EQ(sha256File(p).value(), f["sha256"].get<std::string>());
  }
  auto depth = io::readTiff(dir_ / "out" / "depth.tiff");
  ASSERT_TRUE(depth.ok());
  EXPECT_EQ(depth->type(), CV_32F);
  EXPECT_EQ(depth->size(), rig_->layout.roi[0].size());
  auto mesh = io::readPly(dir_ / "out" / "mesh.ply");
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_FALSE(mesh->faces.empty());
  EXPECT_EQ(mesh->colors.size(), mesh->positions.size());
  EXPECT_EQ(mesh->normals.size(), mesh->positions.size());
  for (const char* p : {"confidence", "spread_mm", "pairs", "filled", "surface_quality", "u_px", "v_px"})
    EXPECT_NE(mesh->property(p), nullptr) << p;
  auto cloud = io::readPly(dir_ / "out" / "cloud.ply");
  ASSERT_TRUE(cloud.ok());
  EXPECT_EQ(static_cast<int>(cloud->positions.size()), (*j)["cloud"]["valid_points"].get<int>());
  // How every point was obtained: in the cloud, the mesh and a layer to threshold; the shares in
  // results.json.
  for (const char* p : {"pairs", "filled", "spread_mm", "surface_quality"})
    EXPECT_NE(cloud->property(p), nullptr) << p;
  // depth.tiff keeps 14 mantissa bits: each point's z within 2^-15 of the exact z the cloud stores (≤ 3.9 µm
  // at 128–256 mm, far below the matching noise); u_px/v_px are exact ushort pixel coordinates.
  const io::PlyProperty* u = cloud->property("u_px");
  const io::PlyProperty* v = cloud->property("v_px");
  ASSERT_TRUE(u && v);
  EXPECT_EQ(u->type, io::PlyType::kUInt16);
  for (size_t i = 0; i < cloud->positions.size(); ++i) {
    const float z = cloud->positions[i][2];
    const float stored = depth->at<float>(static_cast<int>(v->values[i]), static_cast<int>(u->values[i]));
    ASSERT_LE(std::abs(double(stored) - z), std::ldexp(std::abs(double(z)), -15)) << "point " << i;
  }
  auto quality = io::readTiff(dir_ / "out" / "surface_quality.tiff");
  ASSERT_TRUE(quality.ok()) << quality.status();
  EXPECT_EQ(quality->type(), CV_8U);
  EXPECT_EQ(cv::countNonZero(*quality), (*j)["cloud"]["valid_points"].get<int>());
  EXPECT_EQ(cv::countNonZero(*quality >= kTwoPairs) + cv::countNonZero(*quality == kOnePair),
            (*j)["cloud"]["matched_points"].get<int>());
  EXPECT_EQ(cv::countNonZero(*quality == kOnePair), (*j)["cloud"]["single_pair_points"].get<int>());
  for (const char* region : {"centre_view", "target_region"}) {
    const auto& sh = (*j)["cloud"]["shares"][region];
    const double matched = sh["matched"].get<double>(), filled = sh["filled"].get<double>();
    EXPECT_GT(sh["pixels"].get<int>(), 0) << region;
    EXPECT_NEAR(matched + filled + sh["empty"].get<double>(), 1.0, 1e-9) << region;
    EXPECT_LE(sh["single_pair"].get<double>(), matched) << region;
  }
  const auto& centre = (*j)["cloud"]["shares"]["centre_view"];
  EXPECT_EQ(centre["pixels"].get<int>(), cv::countNonZero(rig_->layout.viewMask(views::View::kCentre)));
  EXPECT_NEAR(centre["matched"].get<double>() + centre["filled"].get<double>(),
              (*j)["cloud"]["coverage"].get<double>(), 1e-9);
  // The textured plane fills the centre view: its target region is most of it, and mostly matched.
  EXPECT_GT((*j)["cloud"]["shares"]["target_region"]["pixels"].get<int>(), 0.9 * centre["pixels"].get<int>());
  auto results = io::readJson(dir_ / "out" / "results.json");
  ASSERT_TRUE(results.ok());
  EXPECT_EQ((*results)["files"], (*j)["files"]);
}

TEST_F(CaptureTest, BadCapturesGiveClearErrors) {
  ReconstructionOptions o;
  EXPECT_EQ(reconstructCapture(dir_ / "nope", *rig_, o, dir_ / "out", clock_).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(reconstructCapture(dir_ / "cap", *rig_, o, dir_ / "out", clock_).status().code(),
            absl::StatusCode::kNotFound);  // no manifest
  writeCapture("complete", cv::Mat());
  auto missing = reconstructCapture(dir_ / "cap", *rig_, o, dir_ / "out", clock_);
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(messageOf(missing.status()).find("multiview.tiff"), std::string::npos);
  writeCapture("in_progress", *image_);
  EXPECT_EQ(reconstructCapture(dir_ / "cap", *rig_, o, dir_ / "out", clock_).status().code(),
            absl::StatusCode::kFailedPrecondition);
  writeCapture("complete", cv::Mat(300, 400, CV_8UC3, cv::Scalar(50, 60, 70)));
  auto size = reconstructCapture(dir_ / "cap", *rig_, o, dir_ / "out", clock_);
  EXPECT_EQ(size.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(messageOf(size.status()).find("400×300"), std::string::npos);
  ASSERT_TRUE(writeFileAtomic(dir_ / "cap" / "dslr" / "multiview.tiff", "garbage").ok());
  EXPECT_EQ(reconstructCapture(dir_ / "cap", *rig_, o, dir_ / "out", clock_).status().code(),
            absl::StatusCode::kDataLoss);
}

TEST_F(CaptureTest, CommandLineReconstructs) {
  // The build makes the binary before this test (add_dependencies): missing, it is a failure, not a skip.
  ASSERT_TRUE(fs::exists(mvhsi::testing::mvhsiBinary())) << mvhsi::testing::mvhsiBinary() << " not built";
  writeCapture("complete", *image_);
  views::Rig rig = *rig_;
  ASSERT_TRUE(views::writeRig(dir_ / "rig.yml", &rig).ok());
  const auto run = mvhsi::testing::runMvhsi(
      fmt::format("reconstruct {} --rig {} --out {} --mesh-step 3", (dir_ / "cap").string(),
                  (dir_ / "rig.yml").string(), (dir_ / "out").string()),
      dir_);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto j = nlohmann::json::parse(run.out);
  EXPECT_GT(j["cloud"]["coverage"].get<double>(), 0.9);
  EXPECT_TRUE(fs::exists(dir_ / "out" / "mesh.ply"));
  // A plane measured on the mesh says how much of it was hole-filled: its vertices of surface quality 1.
  const auto ply = io::readPly(dir_ / "out" / "mesh.ply");
  ASSERT_TRUE(ply.ok()) << ply.status();
  ASSERT_NE(ply->property("surface_quality"), nullptr);
  const auto& quality = ply->property("surface_quality")->values;
  const auto filled = std::count(quality.begin(), quality.end(), 1.0f);
  const auto plane =
      mvhsi::testing::runMvhsi(fmt::format("measure plane {}", (dir_ / "out" / "mesh.ply").string()), dir_);
  ASSERT_EQ(plane.exit_code, 0) << plane.err;
  const auto pj = nlohmann::json::parse(plane.out);
  EXPECT_EQ(pj["filled_points"].get<long>(), filled);
  EXPECT_NEAR(pj["filled_share"].get<double>(), double(filled) / double(quality.size()), 1e-9);
  // A corrupt rig file is refused before anything is read.
  ASSERT_TRUE(writeFileAtomic(dir_ / "bad.yml", "%YAML:1.0\n---\nschema: \"mvhsi.calibration/1\"\n").ok());
  const auto bad =
      mvhsi::testing::runMvhsi(fmt::format("reconstruct {} --rig {} --out {}", (dir_ / "cap").string(),
                                           (dir_ / "bad.yml").string(), (dir_ / "out2").string()),
                               dir_);
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("bad.yml"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace mvhsi::recon
