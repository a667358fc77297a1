// SPDX-License-Identifier: Apache-2.0
// The capture domain's enumerations and their one string form (files and the wire).
#include "core/capture/types.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mvhsi::capture {
namespace {

using ::testing::HasSubstr;

template <typename E, typename Parse>
void expectRoundTrip(std::initializer_list<std::pair<E, const char*>> names, Parse parse) {
  for (const auto& [value, text] : names) {
    EXPECT_EQ(toString(value), text);
    auto back = parse(text);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(*back, value) << text;
  }
}

TEST(CaptureTypes, EveryValueHasTheStringTheFilesUse) {
  expectRoundTrip<CaptureKind>({{CaptureKind::Subject, "subject"}, {CaptureKind::Reference, "reference"}},
                               parseCaptureKind);
  expectRoundTrip<CaptureState>({{CaptureState::InProgress, "in_progress"},
                                 {CaptureState::Complete, "complete"},
                                 {CaptureState::Incomplete, "incomplete"},
                                 {CaptureState::Aborted, "aborted"},
                                 {CaptureState::Failed, "failed"}},
                                parseCaptureState);
  expectRoundTrip<SpectralMode>({{SpectralMode::Lctf, "lctf"}, {SpectralMode::Ol490, "ol490"}},
                                parseSpectralMode);
  expectRoundTrip<ProcessingState>({{ProcessingState::None, ""},
                                    {ProcessingState::Queued, "queued"},
                                    {ProcessingState::Running, "running"},
                                    {ProcessingState::Complete, "complete"},
                                    {ProcessingState::Failed, "failed"},
                                    {ProcessingState::Interrupted, "interrupted"},
                                    {ProcessingState::Skipped, "skipped"},
                                    {ProcessingState::Cancelled, "cancelled"}},
                                   parseProcessingState);
}

TEST(CaptureTypes, UnknownTextIsRefusedNamingTheChoices) {
  auto kind = parseCaptureKind("calibration");
  EXPECT_EQ(kind.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(kind.status()),
              HasSubstr("capture kind 'calibration' unknown (use subject, reference)"));
  EXPECT_FALSE(parseCaptureState("Complete").ok());  // the files' spelling only
  EXPECT_FALSE(parseSpectralMode("").ok());
  EXPECT_THAT(messageOf(parseProcessingState("done").status()), HasSubstr("queued, running"));
}

}  // namespace
}  // namespace mvhsi::capture
