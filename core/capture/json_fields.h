// SPDX-License-Identifier: Apache-2.0
// Typed reading of one JSON object of a capture file, for the readers in this folder: absent or null
// fields keep the caller's default, a field of the wrong type is InvalidArgument naming the file and the
// field's path ("manifest.json: field 'bands[2].gain' …").
#pragma once

#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <type_traits>

#include "core/base/json_integer.h"
#include "core/base/status.h"

namespace mvhsi::capture {

// `text` parsed; `not_json` (with the parser's message) when it is not JSON at all.
inline StatusOr<nlohmann::json> parseJsonText(
    std::string_view text, std::string_view source,
    absl::StatusCode not_json = absl::StatusCode::kInvalidArgument) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    return Status(not_json, fmt::format("{}: not valid JSON ({})", source, e.what()));
  }
}

class JsonFields {
 public:
  // `path` is the object's place in the file ("" for the top level, "bands[2]", "rig.calibration").
  JsonFields(const nlohmann::json& object, std::string_view source, std::string path = "")
      : j_(object), source_(source), path_(std::move(path)) {}

  template <typename T>
  Status get(const char* key, T& out, bool required = false) const {
    auto it = j_.find(key);
    if (it == j_.end() || it->is_null()) {
      if (required)
        return absl::InvalidArgumentError(fmt::format("{}: missing field '{}'", source_, name(key)));
      return OkStatus();
    }
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      // nlohmann converts any number with a plain cast: 1e60 or 2.5 into an integer is undefined or silently
      // truncated (found by fuzzing: tests/fuzz/corpus/manifest/regress-*). A whole number in T's range only.
      if (!integerFits<T>(*it))
        return absl::InvalidArgumentError(
            fmt::format("{}: field '{}' must be an integer from {} to {}, got {}", source_, name(key),
                        std::numeric_limits<T>::min(), std::numeric_limits<T>::max(), it->dump()));
    }
    try {
      out = it->get<T>();
    } catch (const nlohmann::json::exception& e) {
      return absl::InvalidArgumentError(
          fmt::format("{}: field '{}' has the wrong type ({})", source_, name(key), e.what()));
    }
    return OkStatus();
  }
  Status require(const char* key, auto& out) const { return get(key, out, true); }
  // The file's "schema", which must be `expected`.
  Status requireSchema(const char* expected, std::string& out) const {
    MVHSI_RETURN_IF_ERROR(require("schema", out));
    if (out != expected)
      return absl::InvalidArgumentError(
          fmt::format("{}: schema '{}' is not {} (written by another version?)", source_, out, expected));
    return OkStatus();
  }
  // A string field naming one of an enumeration's values; `parse` is the enumeration's parseX (types.h).
  template <typename E, typename Parse>
  Status getEnum(const char* key, E& out, Parse parse, bool required = false) const {
    std::string text;
    if (!member(key) && !required) return OkStatus();
    MVHSI_RETURN_IF_ERROR(get(key, text, required));
    auto value = parse(text);
    if (!value.ok())
      return absl::InvalidArgumentError(
          fmt::format("{}: field '{}': {}", source_, name(key), messageOf(value.status())));
    out = *value;
    return OkStatus();
  }

  // The member `key`; nullptr when absent or null.
  const nlohmann::json* member(const char* key) const {
    auto it = j_.find(key);
    return it != j_.end() && !it->is_null() ? &*it : nullptr;
  }
  // The member `key` when it is an object (nullptr when absent or not an object).
  const nlohmann::json* object(const char* key) const {
    const nlohmann::json* m = member(key);
    return m && m->is_object() ? m : nullptr;
  }
  JsonFields child(const nlohmann::json& object, std::string_view key) const {
    return JsonFields(object, source_, name(key));
  }
  // The member `key` as an array: nullptr when absent; InvalidArgument when it is something else.
  StatusOr<const nlohmann::json*> array(const char* key) const {
    const nlohmann::json* m = member(key);
    if (m && !m->is_array())
      return absl::InvalidArgumentError(fmt::format("{}: '{}' is not a list", source_, name(key)));
    return m;
  }
  std::string name(std::string_view key) const {
    return path_.empty() ? std::string(key) : fmt::format("{}.{}", path_, key);
  }
  std::string_view source() const { return source_; }

 private:
  const nlohmann::json& j_;
  std::string_view source_;
  std::string path_;
};

struct FileEntry;
// A files[] entry of a manifest or results file (path and sha256 required).
StatusOr<FileEntry> parseFileEntry(const JsonFields& f);

}  // namespace mvhsi::capture
