// SPDX-License-Identifier: Apache-2.0
#include "daemon/controller/request_checks.h"

#include <fmt/format.h>

#include "daemon/storage/capture_store.h"

namespace mvhsi::daemon {

namespace {

// Length of the UTF-8 sequence starting at s[i], 0 if it is not a valid one (overlong forms, surrogates and
// code points above U+10FFFF included).
size_t utf8Length(std::string_view s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return 1;
  size_t n = 0;
  uint32_t cp = 0;
  if ((c & 0xE0) == 0xC0) {
    n = 2;
    cp = c & 0x1F;
  } else if ((c & 0xF0) == 0xE0) {
    n = 3;
    cp = c & 0x0F;
  } else if ((c & 0xF8) == 0xF0) {
    n = 4;
    cp = c & 0x07;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  for (size_t k = 1; k < n; ++k) {
    if ((b(i + k) & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (b(i + k) & 0x3F);
  }
  constexpr uint32_t kMin[] = {0, 0, 0x80, 0x800, 0x10000};
  if (cp < kMin[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

}  // namespace

std::string quoteForError(std::string_view value) {
  std::string out(value.substr(0, 64));
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) c = '?';
  return "'" + out + (value.size() > 64 ? "…'" : "'");
}

std::string clipText(std::string_view value, TextLimit limit) {
  static constexpr std::string_view kReplacement = "\xEF\xBF\xBD", kEllipsis = "\xE2\x80\xA6";
  std::string out;
  for (size_t i = 0; i < value.size();) {
    const unsigned char c = static_cast<unsigned char>(value[i]);
    const size_t n = utf8Length(value, i);
    const bool control = (c < 0x20 || c == 0x7F) && !(limit.newlines && (c == '\n' || c == '\t'));
    const std::string_view piece = n == 0 || control ? kReplacement : value.substr(i, n);
    if (out.size() + piece.size() > limit.max_bytes) {
      while (!out.empty() && out.size() + kEllipsis.size() > limit.max_bytes) {
        // back off one whole character
        size_t cut = out.size() - 1;
        while (cut > 0 && (static_cast<unsigned char>(out[cut]) & 0xC0) == 0x80) --cut;
        out.resize(cut);
      }
      return out.append(kEllipsis);
    }
    out.append(piece);
    i += n == 0 ? 1 : n;
  }
  return out;
}

Status checkText(std::string_view field, std::string_view value, TextLimit limit) {
  if (value.size() > limit.max_bytes)
    return absl::InvalidArgumentError(fmt::format("{} is {} bytes long; at most {} bytes are allowed", field,
                                                  value.size(), limit.max_bytes));
  for (size_t i = 0; i < value.size();) {
    const unsigned char c = static_cast<unsigned char>(value[i]);
    const bool allowed_space = limit.newlines && (c == '\n' || c == '\t');
    if ((c < 0x20 || c == 0x7F) && !allowed_space)
      return absl::InvalidArgumentError(fmt::format(
          "{} contains the control character 0x{:02x} at byte {}; {}", field, c, i,
          limit.newlines ? "only newlines and tabs are allowed" : "use printable characters only"));
    const size_t n = utf8Length(value, i);
    if (n == 0) return absl::InvalidArgumentError(fmt::format("{} is not valid UTF-8 (byte {})", field, i));
    i += n;
  }
  return OkStatus();
}

Status checkCaptureId(std::string_view field, const std::string& value) {
  if (isValidCaptureId(value)) return OkStatus();
  return absl::InvalidArgumentError(
      fmt::format("{}: {} is not a capture id (YYYYMMDDTHHMMSSZ-xxxxxx, as mvhsictl list shows them)", field,
                  quoteForError(value)));
}

Status checkOptionalCaptureId(std::string_view field, const std::string& value) {
  return value.empty() ? OkStatus() : checkCaptureId(field, value);
}

Status checkCaptureRequest(const CaptureRequest& r) {
  MVHSI_RETURN_IF_ERROR(checkText("subject_id", r.subject_id, kIdLimit));
  MVHSI_RETURN_IF_ERROR(checkText("session_id", r.session_id, kIdLimit));
  MVHSI_RETURN_IF_ERROR(checkText("notes", r.notes, kNotesLimit));
  return checkOptionalCaptureId("references_from", r.references_from);
}

}  // namespace mvhsi::daemon
