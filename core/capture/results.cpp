// SPDX-License-Identifier: Apache-2.0
#include "core/capture/results.h"

#include "core/base/atomic_file.h"
#include "core/capture/json_fields.h"

namespace mvhsi::capture {
namespace {

using nlohmann::json;

// A part's summary: an object (a list for regions), kept as its module wrote it.
Status getSection(const JsonFields& f, const char* key, json& out) {
  const json* m = f.member(key);
  if (!m) return OkStatus();
  if (!m->is_object() && !m->is_array())
    return absl::InvalidArgumentError(
        fmt::format("{}: field '{}' is neither an object nor a list", f.source(), key));
  out = *m;
  return OkStatus();
}

}  // namespace

json Results::toJson() const {
  json j;
  j["schema"] = schema;
  j["software"] = {{"name", software.name}, {"version", software.version}, {"git", software.git}};
  j["capture_id"] = capture_id;
  j["oximetry"] = oximetry;
  j["reconstruction"] = reconstruction;
  if (registration) j["registration"] = *registration;
  j["fusion"] = fusion;
  if (regions) j["regions"] = *regions;
  j["files"] = json::array();
  for (const FileEntry& f : files) j["files"].push_back(capture::toJson(f));
  j["fused"] = fused;
  j["complete"] = complete;
  j["warnings"] = warnings;
  j["notes"] = notes;
  j["created_at"] = created_at;
  return j;
}

std::string Results::dump() const { return toJson().dump(2) + "\n"; }

StatusOr<Results> resultsFromJson(const json& j, std::string_view source) {
  if (!j.is_object()) return absl::InvalidArgumentError(fmt::format("{}: not a JSON object", source));
  const JsonFields top(j, source);
  Results r;
  MVHSI_RETURN_IF_ERROR(top.requireSchema(kResultsSchema, r.schema));
  if (const json* s = top.object("software")) {
    const JsonFields f = top.child(*s, "software");
    MVHSI_RETURN_IF_ERROR(f.get("name", r.software.name));
    MVHSI_RETURN_IF_ERROR(f.get("version", r.software.version));
    MVHSI_RETURN_IF_ERROR(f.get("git", r.software.git));
  }
  MVHSI_RETURN_IF_ERROR(top.get("capture_id", r.capture_id));
  MVHSI_RETURN_IF_ERROR(top.get("created_at", r.created_at));
  MVHSI_RETURN_IF_ERROR(getSection(top, "oximetry", r.oximetry));
  MVHSI_RETURN_IF_ERROR(getSection(top, "reconstruction", r.reconstruction));
  MVHSI_RETURN_IF_ERROR(getSection(top, "fusion", r.fusion));
  for (auto [key, out] : {std::pair{"registration", &r.registration}, std::pair{"regions", &r.regions}}) {
    if (!top.member(key)) continue;
    json section;
    MVHSI_RETURN_IF_ERROR(getSection(top, key, section));
    *out = std::move(section);
  }
  MVHSI_ASSIGN_OR_RETURN(const json* files, top.array("files"));
  for (size_t i = 0; files && i < files->size(); ++i) {
    MVHSI_ASSIGN_OR_RETURN(FileEntry e,
                           parseFileEntry(JsonFields((*files)[i], source, fmt::format("files[{}]", i))));
    r.files.push_back(std::move(e));
  }
  MVHSI_RETURN_IF_ERROR(top.get("fused", r.fused));
  MVHSI_RETURN_IF_ERROR(top.get("complete", r.complete));
  MVHSI_RETURN_IF_ERROR(top.get("warnings", r.warnings));
  MVHSI_RETURN_IF_ERROR(top.get("notes", r.notes));
  return r;
}

StatusOr<Results> parseResults(std::string_view text, std::string_view source) {
  MVHSI_ASSIGN_OR_RETURN(const json j, parseJsonText(text, source));
  return resultsFromJson(j, source);
}

StatusOr<Results> readResults(const std::filesystem::path& dir) {
  const std::filesystem::path path = dir / kResultsFile;
  MVHSI_ASSIGN_OR_RETURN(std::string text, readFile(path));
  return parseResults(text, path.string());
}

}  // namespace mvhsi::capture
