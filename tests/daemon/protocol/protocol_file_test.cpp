// SPDX-License-Identifier: Apache-2.0
// Protocol files: the shipped protocols as the issue and the paper describe them, and malformed files whose
// errors name the file, the line and the key.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "daemon/protocol/protocol.h"
#include "daemon/protocol/protocol_library.h"

namespace mvhsi::daemon::protocol {
namespace {

using ::testing::HasSubstr;

std::string errorOf(const std::string& text) {
  auto p = parseProtocol(text, "my.yaml");
  EXPECT_FALSE(p.ok()) << text;
  if (!p.ok()) {
    EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument) << p.status();
  }
  return p.ok() ? "" : messageOf(p.status());
}

constexpr const char* kMinimal = R"(schema: mvhsi.protocol/1
name: tiny
stages:
  - name: only
    count: 2
    cadence: fastest
)";

TEST(ProtocolFileTest, ShippedOcclusionIsThePapersOneTwoFourMinutes) {
  auto p = shippedProtocol("occlusion");
  ASSERT_TRUE(p.ok()) << p.status();
  ASSERT_EQ(p->stages.size(), 4u);
  EXPECT_EQ(p->stages[0].kind, StageKind::Reference);
  EXPECT_EQ(p->stages[1].name, "baseline");
  EXPECT_EQ(p->stages[1].duration_s, 60);
  EXPECT_EQ(p->stages[2].name, "occlusion");
  EXPECT_EQ(p->stages[2].duration_s, 120);
  EXPECT_FALSE(p->stages[2].resumable);
  EXPECT_EQ(p->stages[3].name, "reperfusion");
  EXPECT_EQ(p->stages[3].duration_s, 240);
  for (size_t i = 1; i < 4; ++i) {
    EXPECT_EQ(p->stages[i].cadence_s, 10) << i;
    EXPECT_FALSE(p->stages[i].prompt.empty()) << i;
    EXPECT_EQ(p->stages[i].capture.wavelengths_nm.size(), 5u);
  }
  EXPECT_THAT(p->stages[2].prompt, HasSubstr("180 mmHg"));
  EXPECT_EQ(p->plannedCaptures(), 1 + 6 + 12 + 24);
  EXPECT_DOUBLE_EQ(p->plannedDurationS(), 420);
  EXPECT_EQ(p->sha256.size(), 64u);
}

TEST(ProtocolFileTest, ShippedBloodPhantomHasSevenRecipesEachWithAPrompt) {
  auto p = shippedProtocol("blood-phantom");
  ASSERT_TRUE(p.ok()) << p.status();
  int recipes = 0;
  for (const Stage& s : p->stages) {
    if (s.kind != StageKind::Subject) continue;
    ++recipes;
    EXPECT_THAT(s.prompt, HasSubstr(fmt::format("Recipe {}", recipes)));
    EXPECT_EQ(s.capture.mode, SpectralMode::Ol490);
    ASSERT_TRUE(s.simulation.has_value());
    EXPECT_EQ(s.simulation->params.at("recipe"), std::to_string(recipes));
  }
  EXPECT_EQ(recipes, 7);
  auto all = shippedProtocols();
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->size(), 2u);
  EXPECT_THAT(messageOf(shippedProtocol("nope").status()), HasSubstr("shipped: blood-phantom, occlusion"));
}

TEST(ProtocolFileTest, MinimalProtocolTakesDefaults) {
  auto p = parseProtocol(kMinimal, "my.yaml");
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->title, "tiny");
  EXPECT_FALSE(p->stages[0].cadence_s.has_value());
  EXPECT_TRUE(p->stages[0].resumable);
  // device_lost watches every stage unless the protocol configures its own suspenders.
  EXPECT_EQ(p->stages[0].suspenders, (std::set<SuspenderKind>{SuspenderKind::DeviceLost}));
  EXPECT_EQ(p->stages[0].capture.content, Content::Full);
  EXPECT_EQ(p->plannedCaptures(), 2);
}

TEST(ProtocolFileTest, StageCaptureOverridesTheDefaults) {
  auto p = parseProtocol(R"(schema: mvhsi.protocol/1
name: over
defaults: {wavelengths_nm: [520, 560], exposure_s: 0.2, mode: lctf}
stages:
  - name: a
    duration_s: 30
    cadence_s: 10
    capture: {content: cube, exposure_s: [0.1, 0.3]}
)",
                         "my.yaml");
  ASSERT_TRUE(p.ok()) << p.status();
  const CaptureSpec& c = p->stages[0].capture;
  EXPECT_EQ(c.content, Content::Cube);
  EXPECT_EQ(c.wavelengths_nm, (std::vector<double>{520, 560}));
  EXPECT_EQ(c.exposures_s, (std::vector<double>{0.1, 0.3}));
  EXPECT_EQ(p->plannedCaptures(), 3);
}

TEST(ProtocolFileTest, MalformedFilesNameFileLineAndKey) {
  EXPECT_THAT(errorOf("name: x\nstages: []\n"), HasSubstr("my.yaml"));
  EXPECT_THAT(errorOf("name: x\nstages: []\n"), HasSubstr("schema is required"));
  EXPECT_THAT(errorOf("schema: mvhsi.protocol/2\nname: x\nstages: [{name: a, count: 1, cadence: fastest}]\n"),
              HasSubstr("'mvhsi.protocol/2' is not a schema this daemon reads (it reads mvhsi.protocol/1)"));
  EXPECT_THAT(errorOf(std::string(kMinimal) + "colour: blue\n"), HasSubstr("unknown key 'colour'"));
  // A bad value deep in the file: its line and the full key path.
  EXPECT_THAT(errorOf(R"(schema: mvhsi.protocol/1
name: x
stages:
  - name: a
    count: 1
    cadence: fastest
  - name: b
    duration_s: 60
    cadence_s: -5
)"),
              HasSubstr("my.yaml:9: stages[1].cadence_s must be ≥"));
  EXPECT_THAT(errorOf(R"(schema: mvhsi.protocol/1
name: x
stages:
  - name: a
    duration_s: 60
    count: 3
    cadence_s: 10
)"),
              HasSubstr("give exactly one of duration_s (a timed stage) and count"));
  EXPECT_THAT(errorOf(R"(schema: mvhsi.protocol/1
name: x
stages:
  - name: a
    duration_s: 60
)"),
              HasSubstr("give exactly one of cadence_s"));
  EXPECT_THAT(errorOf(R"(schema: mvhsi.protocol/1
name: x
stages:
  - {name: a, count: 1, cadence: fastest}
  - {name: a, count: 1, cadence: fastest}
)"),
              HasSubstr("my.yaml:5: stages[1].name 'a' is used by an earlier stage"));
  EXPECT_THAT(errorOf(R"(schema: mvhsi.protocol/1
name: x
stages:
  - {name: a, count: 1, cadence: fastest, suspenders: [motion]}
)"),
              HasSubstr("'motion' is not configured under the protocol's suspenders:"));
  EXPECT_THAT(errorOf(R"(schema: mvhsi.protocol/1
name: x
suspenders: {ambient_light: {trip_dn: 100, resume_dn: 150}}
stages:
  - {name: a, count: 1, cadence: fastest}
)"),
              HasSubstr("suspenders.ambient_light.resume_dn must be below trip_dn"));
  EXPECT_THAT(errorOf(R"(schema: mvhsi.protocol/1
name: x
stages:
  - {name: a, count: 1, cadence: fastest, resumable: perhaps}
)"),
              HasSubstr("stages[0].resumable must be true or false, got 'perhaps'"));
  EXPECT_THAT(errorOf(R"(schema: mvhsi.protocol/1
name: x
defaults: {wavelengths_nm: [520, 540, 560], exposure_s: [0.1, 0.2]}
stages:
  - {name: a, count: 1, cadence: fastest}
)"),
              HasSubstr("has 2 values for 3 wavelengths"));
  EXPECT_THAT(errorOf(R"(schema: mvhsi.protocol/1
name: x
stages:
  - {name: a, count: 1, cadence: fastest}
  - {name: refs, kind: reference}
)"),
              HasSubstr("no subject stage follows it"));
  EXPECT_THAT(errorOf("schema: mvhsi.protocol/1\nname: bad name!\nstages: []\n"), HasSubstr("name must be"));
  EXPECT_THAT(errorOf("schema: mvhsi.protocol/1\nname: x\nstages: [\n"), HasSubstr("my.yaml"));
  EXPECT_THAT(errorOf("- just\n- a list\n"),
              HasSubstr("my.yaml: a protocol is a mapping (schema:, name:, stages:, …)"));
}

TEST(ProtocolFileTest, PlannedCountIsOneCaptureAtEveryCadenceMultipleBeforeTheEnd) {
  EXPECT_EQ(plannedCount(60, 10), 6);
  EXPECT_EQ(plannedCount(61, 10), 7);
  EXPECT_EQ(plannedCount(5, 10), 1);
  EXPECT_EQ(plannedCount(0, 10), 0);
}

}  // namespace
}  // namespace mvhsi::daemon::protocol
