// SPDX-License-Identifier: Apache-2.0
// The request field limits: what passes, what is refused and how the message names it; clipping of text
// stored by older versions.
#include "daemon/controller/request_checks.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mvhsi::daemon {
namespace {

using ::testing::HasSubstr;

TEST(RequestChecksTest, TextWithinTheLimitPasses) {
  EXPECT_TRUE(checkText("subject_id", "", kIdLimit).ok());
  EXPECT_TRUE(checkText("subject_id", "P-0042/visit 3", kIdLimit).ok());
  EXPECT_TRUE(checkText("subject_id", std::string(64, 'x'), kIdLimit).ok());
  EXPECT_TRUE(checkText("notes", "Größe ✓ 😀\n\tzweite Zeile", kNotesLimit).ok());
}

TEST(RequestChecksTest, RefusalsNameTheFieldAndTheLimit) {
  struct Case {
    std::string value;
    TextLimit limit;
    std::string message;
  };
  const std::vector<Case> cases = {
      {std::string(65, 'x'), kIdLimit, "f is 65 bytes long; at most 64 bytes are allowed"},
      {std::string("a\0b", 3), kIdLimit, "f contains the control character 0x00 at byte 1"},
      {"a\nb", kIdLimit, "f contains the control character 0x0a at byte 1; use printable characters only"},
      {"a\x7f", kNotesLimit, "f contains the control character 0x7f at byte 1; only newlines and tabs"},
      {"\xff", kNotesLimit, "f is not valid UTF-8 (byte 0)"},
      {"ok\xe2\x82", kNotesLimit, "f is not valid UTF-8 (byte 2)"},  // truncated sequence
      {"\xe0\x80\xaf", kNotesLimit, "f is not valid UTF-8"},         // overlong
      {"\xed\xa0\x80", kNotesLimit, "f is not valid UTF-8"},         // UTF-16 surrogate
      {"\xf4\x90\x80\x80", kNotesLimit, "f is not valid UTF-8"},     // above U+10FFFF
  };
  for (const auto& c : cases) {
    const Status st = checkText("f", c.value, c.limit);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << c.message;
    EXPECT_THAT(messageOf(st), HasSubstr(c.message));
  }
}

TEST(RequestChecksTest, CaptureIdsAreNeverPaths) {
  EXPECT_TRUE(checkCaptureId("id", "20261214T171120Z-3f9a0c").ok());
  EXPECT_TRUE(checkOptionalCaptureId("references_from", "").ok());
  EXPECT_FALSE(checkCaptureId("id", "").ok());
  for (const char* bad :
       {"..", "../20261214T171120Z-3f9a0c", "/20261214T171120Z-3f9a0c", "20261214T171120Z-3f9a0c/",
        "20261214T171120Z-3F9A0C", "20261214T171120Z-3f9a0c\n"}) {
    const Status st = checkOptionalCaptureId("references_from", bad);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_THAT(messageOf(st), HasSubstr("references_from: '")) << bad;
  }
  // The refused value is quoted without its control characters and cut at 64 bytes.
  EXPECT_THAT(messageOf(checkCaptureId("id", "a\nb")), HasSubstr("'a?b'"));
  EXPECT_THAT(messageOf(checkCaptureId("id", std::string(1000, 'z'))),
              HasSubstr(std::string(64, 'z') + "…'"));
}

TEST(RequestChecksTest, ClippedTextAlwaysPassesTheCheck) {
  EXPECT_EQ(clipText("fine", kIdLimit), "fine");
  EXPECT_EQ(clipText(std::string("a\0b\xff", 4), kIdLimit), "a\uFFFDb\uFFFD");
  EXPECT_EQ(clipText("line\nbreak", kNotesLimit), "line\nbreak");
  const std::string clipped = clipText(std::string(100, 'x'), kIdLimit);
  EXPECT_EQ(clipped, std::string(61, 'x') + "…");
  // Never cut inside a character.
  std::string umlauts;
  for (int i = 0; i < 40; ++i) umlauts += "ü";
  const std::string cut = clipText(umlauts, kIdLimit);
  EXPECT_LE(cut.size(), 64u);
  EXPECT_TRUE(checkText("subject_id", cut, kIdLimit).ok());
  for (const std::string& s : {std::string(5000, '\x01'), std::string(3000, '\xc3'), std::string(9000, 'n')})
    EXPECT_TRUE(checkText("notes", clipText(s, kNotesLimit), kNotesLimit).ok());
}

}  // namespace
}  // namespace mvhsi::daemon
