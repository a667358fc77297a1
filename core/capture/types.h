// SPDX-License-Identifier: Apache-2.0
// The capture domain's enumerations (docs/capture-format.md). Code holds these; their strings exist only in
// files (manifest.json, catalogue rows) and on the wire, converted here and nowhere else.
#pragma once

#include <string_view>

#include "core/base/status.h"

namespace mvhsi::capture {

// "subject": DSLR shot + bands; "reference": white and/or dark frames only.
enum class CaptureKind { Subject, Reference };

// "in_progress" | "complete" | "incomplete" (interrupted by a crash; set by reconciliation) | "aborted" |
// "failed".
enum class CaptureState { InProgress, Complete, Incomplete, Aborted, Failed };

// "lctf": tunable filter in front of the CCD with a broadband lamp; "ol490": tunable light source.
enum class SpectralMode { Lctf, Ol490 };

// Post-capture processing of a capture: "" (none) | "queued" | "running" | "complete" | "failed" |
// "interrupted" (the daemon stopped during it) | "skipped" (processing is off) | "cancelled" (a client or
// the capture's protocol run cancelled it: CancelProcessing).
enum class ProcessingState { None, Queued, Running, Complete, Failed, Interrupted, Skipped, Cancelled };

std::string_view toString(CaptureKind kind);
std::string_view toString(CaptureState state);
std::string_view toString(SpectralMode mode);
std::string_view toString(ProcessingState state);

// InvalidArgument naming the accepted values for any other text.
StatusOr<CaptureKind> parseCaptureKind(std::string_view text);
StatusOr<CaptureState> parseCaptureState(std::string_view text);
StatusOr<SpectralMode> parseSpectralMode(std::string_view text);
StatusOr<ProcessingState> parseProcessingState(std::string_view text);

}  // namespace mvhsi::capture
