// SPDX-License-Identifier: Apache-2.0
// results.json's typed reader and writer.
#include "core/capture/results.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mvhsi::capture {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

Results example() {
  Results r;
  r.software.version = "0.1.0";
  r.software.git = "abc1234";
  r.capture_id = "20261214T171120Z-3f9a0c";
  r.created_at = "2026-12-14T17:20:00Z";
  r.oximetry = {{"median_sto2", 0.61}, {"valid_fraction", 0.98}};
  r.reconstruction = {{"skipped", "no rig calibration given (--rig): oximetry only"}};
  r.fusion = {{"skipped", "no rig calibration given (--rig): oximetry only"}};
  r.files = {FileEntry{.path = "oximetry/oximetry_sto2.tif", .sha256 = "ab", .bytes = 12, .role = "sto2"}};
  r.complete = true;
  r.notes = {"white/dark references taken from capture x"};
  return r;
}

TEST(Results, RoundTripsAndLeavesAbsentPartsOut) {
  const Results r = example();
  const json j = r.toJson();
  EXPECT_FALSE(j.contains("registration"));
  EXPECT_FALSE(j.contains("regions"));
  EXPECT_EQ(j["schema"], "mvhsi.results/1");
  EXPECT_EQ(j["files"][0]["bytes"], 12);
  auto back = parseResults(r.dump());
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->toJson(), j);
  EXPECT_FALSE(back->registration.has_value());

  Results with = r;
  with.registration = json{{"inliers", 200}, {"median_px", 0.4}};
  with.regions = json::array({{{"name", "wound"}}});
  with.fused = true;
  auto back2 = resultsFromJson(with.toJson());
  ASSERT_TRUE(back2.ok()) << back2.status();
  EXPECT_EQ((*back2->registration)["inliers"], 200);
  EXPECT_EQ(back2->regions->size(), 1u);
  EXPECT_EQ(back2->toJson(), with.toJson());
}

TEST(Results, MalformedResultsAreRefusedNamingTheField) {
  json j = example().toJson();
  j["schema"] = "mvhsi.reconstruction/1";
  EXPECT_THAT(messageOf(resultsFromJson(j, "p/results.json").status()), HasSubstr("p/results.json: schema"));
  j = example().toJson();
  j["files"][0].erase("sha256");
  EXPECT_THAT(messageOf(resultsFromJson(j).status()), HasSubstr("'files[0].sha256'"));
  j = example().toJson();
  j["oximetry"] = 3;
  EXPECT_EQ(resultsFromJson(j).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(parseResults("{").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(readResults("/nonexistent").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace mvhsi::capture
