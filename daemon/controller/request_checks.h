// SPDX-License-Identifier: Apache-2.0
// Limits on what a client may put in a request's free-text and id fields, checked before a request reaches
// the sequencer, the catalogue or a path. Refusals are InvalidArgument naming the field and the limit. The
// same text goes to the manifest (JSON) and the catalogue (SQLite): characters either would store
// differently (NUL) or that break one-line logs and gRPC trailers (control characters) are refused, so the
// two never disagree.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "core/base/status.h"
#include "daemon/sequencer/sequencer.h"

namespace mvhsi::daemon {

struct TextLimit {
  size_t max_bytes;
  bool newlines;  // \n and \t allowed (free text)
};

inline constexpr TextLimit kIdLimit{64, false};       // subject_id, session_id (pseudonymous codes)
inline constexpr TextLimit kNotesLimit{4096, true};   // notes
inline constexpr TextLimit kReasonLimit{256, false};  // abort reason

// A client's value quoted in an error message: at most 64 bytes, control characters shown as '?'.
std::string quoteForError(std::string_view value);
// `value` made fit for a response however it was stored (captures of versions without these limits):
// invalid UTF-8 and control characters (but \n, \t where allowed) become U+FFFD, and it is cut to
// max_bytes at a character boundary, ending in "…".
std::string clipText(std::string_view value, TextLimit limit);
// Valid UTF-8, at most max_bytes, no NUL or other control character (but \n, \t where allowed).
Status checkText(std::string_view field, std::string_view value, TextLimit limit);
// A capture id (YYYYMMDDTHHMMSSZ-xxxxxx): never a path (no "/", "..", trailing slash), never empty.
Status checkCaptureId(std::string_view field, const std::string& value);
// Empty, or a capture id.
Status checkOptionalCaptureId(std::string_view field, const std::string& value);
// subject_id, session_id, notes, references_from.
Status checkCaptureRequest(const CaptureRequest& request);

}  // namespace mvhsi::daemon
