// SPDX-License-Identifier: Apache-2.0
// `mvhsi fuse CAPTURE --out DIR --progress json`, exactly as the daemon runs it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/core/fusion/synthetic_capture.h"
#include "tests/core/spectral/run_mvhsi.h"
#include "tests/core/spectral/temp_dir.h"

namespace mvhsi::pipeline {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::vector<cv::Mat> flatReflectance() {
  // Any plausible tissue spectrum will do here: these tests are about the protocol, not accuracy.
  const double R[5] = {0.30, 0.22, 0.25, 0.21, 0.55};
  std::vector<cv::Mat> planes;
  for (double r : R) planes.emplace_back(60, 80, CV_32F, cv::Scalar(r));
  return planes;
}

std::vector<nlohmann::json> lines(const std::string& out) {
  std::vector<nlohmann::json> v;
  size_t start = 0;
  while (start < out.size()) {
    const size_t eol = out.find('\n', start);
    const std::string line = out.substr(start, eol - start);
    if (!line.empty()) v.push_back(nlohmann::json::parse(line));
    if (eol == std::string::npos) break;
    start = eol + 1;
  }
  return v;
}

TEST(FuseCli, JsonProgressLinesAndFinalLine) {
  mvhsi::testing::TempDir root;
  mvhsi::testing::CaptureSpec spec;
  spec.reflectance = flatReflectance();
  const fs::path dir = mvhsi::testing::writeCapture(root.path(), spec);
  const auto r = mvhsi::testing::runMvhsi(
      fmt::format("fuse {} --out {} --progress json", dir.string(), (dir / "processed").string()),
      root.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto events = lines(r.out);
  ASSERT_GE(events.size(), 3u);
  double last = 0.0;
  for (size_t i = 0; i + 1 < events.size(); ++i) {
    ASSERT_TRUE(events[i].contains("stage")) << events[i];
    const double p = events[i]["progress"].get<double>();
    EXPECT_GE(p, last);
    EXPECT_LE(p, 1.0);
    last = p;
    EXPECT_TRUE(events[i]["message"].is_string());
  }
  const auto& done = events.back();
  EXPECT_TRUE(done["done"].get<bool>());
  EXPECT_TRUE(done["ok"].get<bool>());
  EXPECT_FALSE(done["fused"].get<bool>());
  EXPECT_TRUE(done["complete"].get<bool>());  // no rig was asked for
  EXPECT_EQ(done["results"].get<std::string>(), (dir / "processed/results.json").string());
  for (const auto& f : done["outputs"]) EXPECT_TRUE(fs::exists(f.get<std::string>())) << f;
}

TEST(FuseCli, FailureIsAFinalLineAndExitCodeOne) {
  mvhsi::testing::TempDir root;
  mvhsi::testing::CaptureSpec spec;
  spec.reflectance = flatReflectance();
  spec.white = false;
  const fs::path dir = mvhsi::testing::writeCapture(root.path(), spec);
  const auto r = mvhsi::testing::runMvhsi(fmt::format("fuse {} --progress json", dir.string()), root.path());
  EXPECT_EQ(r.exit_code, 1);
  const auto events = lines(r.out);
  ASSERT_FALSE(events.empty());
  EXPECT_TRUE(events.back()["done"].get<bool>());
  EXPECT_FALSE(events.back()["ok"].get<bool>());
  EXPECT_THAT(events.back()["error"].get<std::string>(), HasSubstr("no white reference"));
  EXPECT_THAT(r.err, HasSubstr("mvhsi fuse:"));
}

}  // namespace
}  // namespace mvhsi::pipeline
