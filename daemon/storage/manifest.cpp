// SPDX-License-Identifier: Apache-2.0
#include "daemon/storage/manifest.h"

#include <ctime>

namespace mvhsi::daemon {

using nlohmann::json;

std::string formatUtc(std::chrono::system_clock::time_point t) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms >= 0 ? ms / 1000 : (ms - 999) / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z", tm.tm_year + 1900, tm.tm_mon + 1,
                     tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, int(((ms % 1000) + 1000) % 1000));
}

namespace {

json fileJson(const FileEntry& f) {
  json j = {{"path", f.path}, {"sha256", f.sha256}, {"bytes", f.bytes}, {"role", f.role}};
  if (f.corrupt) j["corrupt"] = true;
  return j;
}

// Typed getters that report the offending field.
template <typename T>
Status get(const json& j, const char* key, T& out, bool required = false) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) {
    if (required) return absl::InvalidArgumentError(fmt::format("manifest.json: missing field '{}'", key));
    return OkStatus();
  }
  try {
    out = it->get<T>();
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(
        fmt::format("manifest.json: field '{}' has the wrong type ({})", key, e.what()));
  }
  return OkStatus();
}

StatusOr<FileEntry> parseFile(const json& j) {
  FileEntry f;
  MVHSI_RETURN_IF_ERROR(get(j, "path", f.path, true));
  MVHSI_RETURN_IF_ERROR(get(j, "sha256", f.sha256, true));
  MVHSI_RETURN_IF_ERROR(get(j, "bytes", f.bytes, true));
  MVHSI_RETURN_IF_ERROR(get(j, "role", f.role));
  MVHSI_RETURN_IF_ERROR(get(j, "corrupt", f.corrupt));
  return f;
}

}  // namespace

json Manifest::toJson() const {
  json j;
  j["schema"] = schema;
  j["capture_id"] = capture_id;
  j["state"] = state;
  j["error"] = error;
  j["kind"] = kind;
  j["subject_id"] = subject_id;
  j["session_id"] = session_id;
  j["notes"] = notes;
  j["mode"] = mode;
  j["software"] = {{"name", software.name}, {"version", software.version}, {"git", software.git}};
  j["rig"] = {{"name", rig.name},
              {"config_sha256", rig.config_sha256},
              {"calibration", {{"id", rig.calibration_id}, {"sha256", rig.calibration_sha256}}}};
  if (scene) j["scene"] = {{"name", scene->first}, {"time_s", scene->second}};
  if (!run.id.empty()) j["run"] = {{"id", run.id}, {"stage", run.stage}};
  j["started_at"] = started_at;
  j["finished_at"] = finished_at;
  j["devices"] = json::object();
  for (const auto& [role, d] : devices)
    j["devices"][role] = {{"backend", d.backend},
                          {"model", d.model},
                          {"serial", d.serial},
                          {"firmware", d.firmware},
                          {"properties", d.properties}};
  if (dslr) {
    json d = {{"file", dslr->file},           {"iso", dslr->iso},
              {"shutter_s", dslr->shutter_s}, {"aperture_f", dslr->aperture_f},
              {"bit_depth", dslr->bit_depth}, {"width", dslr->width},
              {"height", dslr->height},       {"captured_at", dslr->captured_at}};
    if (!dslr->raw_file.empty()) {
      d["raw_file"] = dslr->raw_file;
      d["bayer_pattern"] = dslr->bayer_pattern;
    }
    j["dslr"] = d;
  }
  j["bands"] = json::array();
  for (const BandEntry& b : bands) {
    json e = {{"index", b.index},
              {"wavelength_nm", b.wavelength_nm},
              {"fwhm_nm", b.fwhm_nm},
              {"exposure_s", b.exposure_s},
              {"gain", b.gain},
              {"binning", b.binning},
              {"bit_depth", b.bit_depth},
              {"file", b.file},
              {"captured_at", b.captured_at},
              {"sensor_temperature_c", b.sensor_temperature_c}};
    if (!b.white.empty()) {
      e["white"] = b.white;
      e["white_exposure_s"] = b.white_exposure_s;
      if (b.white_gain > 0) e["white_gain"] = b.white_gain;
    }
    if (!b.dark.empty()) {
      e["dark"] = b.dark;
      e["dark_exposure_s"] = b.dark_exposure_s;
      if (b.dark_gain > 0) e["dark_gain"] = b.dark_gain;
    }
    j["bands"].push_back(e);
  }
  j["references_from"] = references_from;
  j["files"] = json::array();
  for (const FileEntry& f : files) j["files"].push_back(fileJson(f));
  if (!recovered_files.empty()) {
    j["recovered_files"] = json::array();
    for (const FileEntry& f : recovered_files) j["recovered_files"].push_back(fileJson(f));
  }
  j["steps_total"] = steps_total;
  j["steps_done"] = steps_done;
  return j;
}

std::string Manifest::dump() const { return toJson().dump(2) + "\n"; }

StatusOr<Manifest> Manifest::fromJson(const json& j) {
  if (!j.is_object()) return absl::InvalidArgumentError("manifest.json: not a JSON object");
  Manifest m;
  MVHSI_RETURN_IF_ERROR(get(j, "schema", m.schema, true));
  if (m.schema != kManifestSchema)
    return absl::InvalidArgumentError(fmt::format(
        "manifest.json: schema '{}' is not {} (written by another version?)", m.schema, kManifestSchema));
  MVHSI_RETURN_IF_ERROR(get(j, "capture_id", m.capture_id, true));
  MVHSI_RETURN_IF_ERROR(get(j, "state", m.state, true));
  MVHSI_RETURN_IF_ERROR(get(j, "error", m.error));
  MVHSI_RETURN_IF_ERROR(get(j, "kind", m.kind));
  MVHSI_RETURN_IF_ERROR(get(j, "subject_id", m.subject_id));
  MVHSI_RETURN_IF_ERROR(get(j, "session_id", m.session_id));
  MVHSI_RETURN_IF_ERROR(get(j, "notes", m.notes));
  MVHSI_RETURN_IF_ERROR(get(j, "mode", m.mode));
  if (auto it = j.find("software"); it != j.end() && it->is_object()) {
    MVHSI_RETURN_IF_ERROR(get(*it, "name", m.software.name));
    MVHSI_RETURN_IF_ERROR(get(*it, "version", m.software.version));
    MVHSI_RETURN_IF_ERROR(get(*it, "git", m.software.git));
  }
  if (auto it = j.find("rig"); it != j.end() && it->is_object()) {
    MVHSI_RETURN_IF_ERROR(get(*it, "name", m.rig.name));
    MVHSI_RETURN_IF_ERROR(get(*it, "config_sha256", m.rig.config_sha256));
    if (auto c = it->find("calibration"); c != it->end() && c->is_object()) {
      MVHSI_RETURN_IF_ERROR(get(*c, "id", m.rig.calibration_id));
      MVHSI_RETURN_IF_ERROR(get(*c, "sha256", m.rig.calibration_sha256));
    }
  }
  if (auto it = j.find("scene"); it != j.end() && it->is_object()) {
    std::string name;
    double t = 0;
    MVHSI_RETURN_IF_ERROR(get(*it, "name", name));
    MVHSI_RETURN_IF_ERROR(get(*it, "time_s", t));
    m.scene = std::make_pair(name, t);
  }
  if (auto it = j.find("run"); it != j.end() && it->is_object()) {
    MVHSI_RETURN_IF_ERROR(get(*it, "id", m.run.id));
    MVHSI_RETURN_IF_ERROR(get(*it, "stage", m.run.stage));
  }
  MVHSI_RETURN_IF_ERROR(get(j, "started_at", m.started_at));
  MVHSI_RETURN_IF_ERROR(get(j, "finished_at", m.finished_at));
  if (auto it = j.find("devices"); it != j.end() && it->is_object()) {
    for (auto d = it->begin(); d != it->end(); ++d) {
      DeviceRecord r;
      MVHSI_RETURN_IF_ERROR(get(d.value(), "backend", r.backend));
      MVHSI_RETURN_IF_ERROR(get(d.value(), "model", r.model));
      MVHSI_RETURN_IF_ERROR(get(d.value(), "serial", r.serial));
      MVHSI_RETURN_IF_ERROR(get(d.value(), "firmware", r.firmware));
      if (auto p = d.value().find("properties"); p != d.value().end()) r.properties = *p;
      m.devices[d.key()] = r;
    }
  }
  if (auto it = j.find("dslr"); it != j.end() && it->is_object()) {
    DslrEntry d;
    MVHSI_RETURN_IF_ERROR(get(*it, "file", d.file, true));
    MVHSI_RETURN_IF_ERROR(get(*it, "raw_file", d.raw_file));
    MVHSI_RETURN_IF_ERROR(get(*it, "bayer_pattern", d.bayer_pattern));
    MVHSI_RETURN_IF_ERROR(get(*it, "iso", d.iso));
    MVHSI_RETURN_IF_ERROR(get(*it, "shutter_s", d.shutter_s));
    MVHSI_RETURN_IF_ERROR(get(*it, "aperture_f", d.aperture_f));
    MVHSI_RETURN_IF_ERROR(get(*it, "bit_depth", d.bit_depth));
    MVHSI_RETURN_IF_ERROR(get(*it, "width", d.width));
    MVHSI_RETURN_IF_ERROR(get(*it, "height", d.height));
    MVHSI_RETURN_IF_ERROR(get(*it, "captured_at", d.captured_at));
    m.dslr = d;
  }
  if (auto it = j.find("bands"); it != j.end() && it->is_array()) {
    for (const json& e : *it) {
      BandEntry b;
      MVHSI_RETURN_IF_ERROR(get(e, "index", b.index, true));
      MVHSI_RETURN_IF_ERROR(get(e, "wavelength_nm", b.wavelength_nm, true));
      MVHSI_RETURN_IF_ERROR(get(e, "fwhm_nm", b.fwhm_nm));
      MVHSI_RETURN_IF_ERROR(get(e, "exposure_s", b.exposure_s));
      MVHSI_RETURN_IF_ERROR(get(e, "gain", b.gain));
      MVHSI_RETURN_IF_ERROR(get(e, "binning", b.binning));
      MVHSI_RETURN_IF_ERROR(get(e, "bit_depth", b.bit_depth));
      MVHSI_RETURN_IF_ERROR(get(e, "file", b.file));
      MVHSI_RETURN_IF_ERROR(get(e, "captured_at", b.captured_at));
      MVHSI_RETURN_IF_ERROR(get(e, "sensor_temperature_c", b.sensor_temperature_c));
      MVHSI_RETURN_IF_ERROR(get(e, "white", b.white));
      MVHSI_RETURN_IF_ERROR(get(e, "white_exposure_s", b.white_exposure_s));
      MVHSI_RETURN_IF_ERROR(get(e, "white_gain", b.white_gain));
      MVHSI_RETURN_IF_ERROR(get(e, "dark", b.dark));
      MVHSI_RETURN_IF_ERROR(get(e, "dark_exposure_s", b.dark_exposure_s));
      MVHSI_RETURN_IF_ERROR(get(e, "dark_gain", b.dark_gain));
      m.bands.push_back(b);
    }
  }
  MVHSI_RETURN_IF_ERROR(get(j, "references_from", m.references_from));
  for (const char* key : {"files", "recovered_files"}) {
    auto it = j.find(key);
    if (it == j.end()) continue;
    if (!it->is_array())
      return absl::InvalidArgumentError(fmt::format("manifest.json: '{}' is not a list", key));
    for (const json& f : *it) {
      MVHSI_ASSIGN_OR_RETURN(FileEntry e, parseFile(f));
      (std::string(key) == "files" ? m.files : m.recovered_files).push_back(e);
    }
  }
  MVHSI_RETURN_IF_ERROR(get(j, "steps_total", m.steps_total));
  MVHSI_RETURN_IF_ERROR(get(j, "steps_done", m.steps_done));
  return m;
}

StatusOr<Manifest> Manifest::parse(const std::string& text) {
  try {
    return fromJson(json::parse(text));
  } catch (const json::exception& e) {
    return absl::DataLossError(fmt::format("manifest.json: not valid JSON ({})", e.what()));
  }
}

const FileEntry* Manifest::file(const std::string& path) const {
  for (const FileEntry& f : files)
    if (f.path == path) return &f;
  return nullptr;
}

}  // namespace mvhsi::daemon
