// SPDX-License-Identifier: Apache-2.0
#include "core/io/json.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/base/atomic_file.h"

namespace mvhsi::io {
namespace {

namespace fs = std::filesystem;

TEST(JsonTest, FileRoundTripAndErrors) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("mvhsi_json_{}", ::getpid());
  fs::create_directories(dir);
  nlohmann::json j = {{"rms_px", 0.25}, {"used", {"a.png", "b.png"}}};
  ASSERT_TRUE(writeJson(dir / "a.json", j).ok());
  auto r = readJson(dir / "a.json");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r, j);
  ASSERT_TRUE(writeFileAtomic(dir / "bad.json", "{\"a\": ").ok());
  EXPECT_EQ(readJson(dir / "bad.json").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(readJson(dir / "none.json").status().code(), absl::StatusCode::kNotFound);
  fs::remove_all(dir);
}

TEST(JsonTest, MatricesAsNestedArrays) {
  cv::Matx33d k(3273.5, 0, 2143.5, 0, 3273.5, 1423.5, 0, 0, 1);
  nlohmann::json j = matToJson(cv::Mat(k));
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 3u);
  EXPECT_EQ(j[0][2].get<double>(), 2143.5);
  auto back = jsonToMat(j, "K");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(cv::norm(*back, cv::Mat(k), cv::NORM_INF), 0.0);
  cv::Mat dist = (cv::Mat_<double>(1, 5) << -0.1, 0.02, 0.001, -0.002, 0.0);
  nlohmann::json dj = matToJson(dist);
  EXPECT_EQ(dj.size(), 5u);
  auto d2 = jsonToMat(dj, "dist", 1, 5);
  ASSERT_TRUE(d2.ok());
  EXPECT_EQ(d2->cols, 5);
  EXPECT_FALSE(jsonToMat(dj, "dist", 3, 3).ok());
  EXPECT_FALSE(jsonToMat(nlohmann::json{{1, 2}, {3}}, "ragged").ok());
  EXPECT_FALSE(jsonToMat(nlohmann::json{"a"}, "text").ok());
}

}  // namespace
}  // namespace mvhsi::io
