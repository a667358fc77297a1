// SPDX-License-Identifier: Apache-2.0
#include "core/capture/types.h"

#include <array>
#include <utility>

namespace mvhsi::capture {
namespace {

template <typename E, size_t N>
using Names = std::array<std::pair<E, std::string_view>, N>;

constexpr Names<CaptureKind, 2> kKinds{
    {{CaptureKind::Subject, "subject"}, {CaptureKind::Reference, "reference"}}};
constexpr Names<CaptureState, 5> kStates{{{CaptureState::InProgress, "in_progress"},
                                          {CaptureState::Complete, "complete"},
                                          {CaptureState::Incomplete, "incomplete"},
                                          {CaptureState::Aborted, "aborted"},
                                          {CaptureState::Failed, "failed"}}};
constexpr Names<SpectralMode, 2> kModes{{{SpectralMode::Lctf, "lctf"}, {SpectralMode::Ol490, "ol490"}}};
constexpr Names<ProcessingState, 8> kProcessing{{{ProcessingState::None, ""},
                                                 {ProcessingState::Queued, "queued"},
                                                 {ProcessingState::Running, "running"},
                                                 {ProcessingState::Complete, "complete"},
                                                 {ProcessingState::Failed, "failed"},
                                                 {ProcessingState::Interrupted, "interrupted"},
                                                 {ProcessingState::Skipped, "skipped"},
                                                 {ProcessingState::Cancelled, "cancelled"}}};

template <typename E, size_t N>
std::string_view nameOf(const Names<E, N>& names, E value) {
  for (const auto& [v, name] : names)
    if (v == value) return name;
  return "unknown";
}

template <typename E, size_t N>
StatusOr<E> valueOf(const Names<E, N>& names, std::string_view text, std::string_view what) {
  std::string accepted;
  for (const auto& [v, name] : names) {
    if (name == text) return v;
    accepted += fmt::format("{}{}", accepted.empty() ? "" : ", ", name);
  }
  return absl::InvalidArgumentError(fmt::format("{} '{}' unknown (use {})", what, text, accepted));
}

}  // namespace

std::string_view toString(CaptureKind kind) { return nameOf(kKinds, kind); }
std::string_view toString(CaptureState state) { return nameOf(kStates, state); }
std::string_view toString(SpectralMode mode) { return nameOf(kModes, mode); }
std::string_view toString(ProcessingState state) { return nameOf(kProcessing, state); }

StatusOr<CaptureKind> parseCaptureKind(std::string_view text) {
  return valueOf(kKinds, text, "capture kind");
}
StatusOr<CaptureState> parseCaptureState(std::string_view text) {
  return valueOf(kStates, text, "capture state");
}
StatusOr<SpectralMode> parseSpectralMode(std::string_view text) {
  return valueOf(kModes, text, "spectral mode");
}
StatusOr<ProcessingState> parseProcessingState(std::string_view text) {
  return valueOf(kProcessing, text, "processing state");
}

}  // namespace mvhsi::capture
