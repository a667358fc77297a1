// SPDX-License-Identifier: Apache-2.0
// What a run's event_update documents carry of a capture's results.json: the whole valid region and the
// tissue mask as separate ROIs (the valid region includes the background the oximetry could fit).
#include "daemon/protocol/processing_results.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "daemon/protocol/protocol.h"

namespace mvhsi::daemon::protocol {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

TEST(ProcessingResultsTest, TissueMaskIsItsOwnRoiBesideTheWholeValidRegion) {
  const json results = {{"oximetry",
                         {{"mean_sto2", 0.64},
                          {"p05_sto2", 0.0},
                          {"p95_sto2", 1.0},
                          {"pixels", 86016},
                          {"valid_pixels", 80929},
                          {"tissue", {{"mean_sto2", 0.765}, {"p95_sto2", 0.9}, {"pixels", 45000}}}}}};
  const json rois = roiSummary(results)["rois"];
  EXPECT_DOUBLE_EQ(rois["valid"]["sto2_mean"].get<double>(), 0.64);
  EXPECT_DOUBLE_EQ(rois["tissue"]["sto2_mean"].get<double>(), 0.765);
  EXPECT_DOUBLE_EQ(rois["tissue"]["sto2_p95"].get<double>(), 0.9);
  EXPECT_EQ(rois["tissue"]["pixels"], 45000);
  EXPECT_TRUE(rois["tissue"]["sto2_p05"].is_null());
}

TEST(ProcessingResultsTest, NoTissueRoiWhenTheResultsHaveNoTissueMask) {
  const json rois = roiSummary({{"oximetry", {{"mean_sto2", 0.5}}}})["rois"];
  EXPECT_TRUE(rois.contains("valid"));
  EXPECT_FALSE(rois.contains("tissue"));
}

TEST(ProcessingResultsTest, ProtocolRoiCannotTakeTheTissueName) {
  auto p = parseProtocol(R"(schema: mvhsi.protocol/1
name: named
rois:
  - {name: tissue, frame: ccd, polygon: [[0, 0], [10, 0], [10, 10]]}
stages:
  - {name: only, count: 1, cadence: fastest}
)",
                         "my.yaml");
  ASSERT_FALSE(p.ok());
  EXPECT_THAT(std::string(p.status().message()), HasSubstr("'tissue' is used twice"));
}

}  // namespace
}  // namespace mvhsi::daemon::protocol
