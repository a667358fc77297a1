// SPDX-License-Identifier: Apache-2.0
// The manifest's one reader. It reads every version the project has written: the daemon's (white_gain and
// dark_gain since they were added; absent before), `mvhsi sim render`'s (no devices, rig.truth), and
// captures made by hand for tests (no file sizes). What a field defaults to when absent is
// docs/capture-format.md, "Reading".
#include <system_error>

#include "core/base/atomic_file.h"
#include "core/capture/json_fields.h"
#include "core/capture/manifest.h"

namespace mvhsi::capture {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// bands[i].stream, white_stream, dark_stream: absent (older manifests) leaves it empty; anything but an
// object of counters is refused.
Status parseStream(const JsonFields& band, const char* key, std::optional<StreamRecord>& out) {
  const json* m = band.member(key);
  if (!m) return OkStatus();
  if (!m->is_object())
    return absl::InvalidArgumentError(
        fmt::format("{}: '{}' is not an object of counters", band.source(), band.name(key)));
  const JsonFields f = band.child(*m, key);
  StreamRecord s;
  MVHSI_RETURN_IF_ERROR(f.get("completed_frames", s.completed_frames));
  MVHSI_RETURN_IF_ERROR(f.get("failed_frames", s.failed_frames));
  MVHSI_RETURN_IF_ERROR(f.get("lost_frames", s.lost_frames));
  MVHSI_RETURN_IF_ERROR(f.get("missing_packets", s.missing_packets));
  MVHSI_RETURN_IF_ERROR(f.get("resent_packets", s.resent_packets));
  out = s;
  return OkStatus();
}

StatusOr<BandEntry> parseBand(const JsonFields& f) {
  BandEntry b;
  MVHSI_RETURN_IF_ERROR(f.require("index", b.index));
  MVHSI_RETURN_IF_ERROR(f.require("wavelength_nm", b.wavelength_nm));
  MVHSI_RETURN_IF_ERROR(f.get("fwhm_nm", b.fwhm_nm));
  MVHSI_RETURN_IF_ERROR(f.get("exposure_s", b.exposure_s));
  MVHSI_RETURN_IF_ERROR(f.get("gain", b.gain));
  MVHSI_RETURN_IF_ERROR(f.get("binning", b.binning));
  MVHSI_RETURN_IF_ERROR(f.get("bit_depth", b.bit_depth));
  MVHSI_RETURN_IF_ERROR(f.get("file", b.file));
  MVHSI_RETURN_IF_ERROR(f.get("captured_at", b.captured_at));
  MVHSI_RETURN_IF_ERROR(f.get("sensor_temperature_c", b.sensor_temperature_c));
  MVHSI_RETURN_IF_ERROR(f.get("white", b.white));
  MVHSI_RETURN_IF_ERROR(f.get("white_exposure_s", b.white_exposure_s));
  MVHSI_RETURN_IF_ERROR(f.get("white_gain", b.white_gain));
  MVHSI_RETURN_IF_ERROR(f.get("dark", b.dark));
  b.dark_exposure_s = b.exposure_s;  // the daemon takes darks at the band's exposure
  MVHSI_RETURN_IF_ERROR(f.get("dark_exposure_s", b.dark_exposure_s));
  MVHSI_RETURN_IF_ERROR(f.get("dark_gain", b.dark_gain));
  for (auto [key, out] : {std::pair{"stream", &b.stream}, std::pair{"white_stream", &b.white_stream},
                          std::pair{"dark_stream", &b.dark_stream}})
    MVHSI_RETURN_IF_ERROR(parseStream(f, key, *out));
  return b;
}

StatusOr<DslrEntry> parseDslr(const JsonFields& f) {
  DslrEntry d;
  MVHSI_RETURN_IF_ERROR(f.require("file", d.file));
  MVHSI_RETURN_IF_ERROR(f.get("raw_file", d.raw_file));
  MVHSI_RETURN_IF_ERROR(f.get("bayer_pattern", d.bayer_pattern));
  MVHSI_RETURN_IF_ERROR(f.get("iso", d.iso));
  MVHSI_RETURN_IF_ERROR(f.get("shutter_s", d.shutter_s));
  MVHSI_RETURN_IF_ERROR(f.get("aperture_f", d.aperture_f));
  MVHSI_RETURN_IF_ERROR(f.get("bit_depth", d.bit_depth));
  MVHSI_RETURN_IF_ERROR(f.get("width", d.width));
  MVHSI_RETURN_IF_ERROR(f.get("height", d.height));
  MVHSI_RETURN_IF_ERROR(f.get("captured_at", d.captured_at));
  return d;
}

// software, rig, scene, the protocol run and devices: where and with what the capture was taken.
Status parseProvenance(const JsonFields& top, Manifest& m) {
  if (const json* s = top.object("software")) {
    const JsonFields f = top.child(*s, "software");
    MVHSI_RETURN_IF_ERROR(f.get("name", m.software.name));
    MVHSI_RETURN_IF_ERROR(f.get("version", m.software.version));
    MVHSI_RETURN_IF_ERROR(f.get("git", m.software.git));
  }
  if (const json* r = top.object("rig")) {
    const JsonFields f = top.child(*r, "rig");
    MVHSI_RETURN_IF_ERROR(f.get("name", m.rig.name));
    MVHSI_RETURN_IF_ERROR(f.get("config_sha256", m.rig.config_sha256));
    if (const json* c = f.object("calibration")) {
      const JsonFields cf = f.child(*c, "calibration");
      MVHSI_RETURN_IF_ERROR(cf.get("id", m.rig.calibration_id));
      MVHSI_RETURN_IF_ERROR(cf.get("sha256", m.rig.calibration_sha256));
    }
  }
  if (const json* s = top.object("scene")) {
    const JsonFields f = top.child(*s, "scene");
    std::string name;
    double t = 0;
    MVHSI_RETURN_IF_ERROR(f.get("name", name));
    MVHSI_RETURN_IF_ERROR(f.get("time_s", t));
    m.scene = std::make_pair(name, t);
  }
  if (const json* r = top.object("run")) {
    const JsonFields f = top.child(*r, "run");
    MVHSI_RETURN_IF_ERROR(f.get("id", m.run.id));
    MVHSI_RETURN_IF_ERROR(f.get("stage", m.run.stage));
  }
  if (const json* d = top.object("devices")) {
    for (auto it = d->begin(); it != d->end(); ++it) {
      const JsonFields f = top.child(it.value(), "devices." + it.key());
      DeviceRecord r;
      MVHSI_RETURN_IF_ERROR(f.get("backend", r.backend));
      MVHSI_RETURN_IF_ERROR(f.get("model", r.model));
      MVHSI_RETURN_IF_ERROR(f.get("serial", r.serial));
      MVHSI_RETURN_IF_ERROR(f.get("firmware", r.firmware));
      if (auto p = it.value().find("properties"); p != it.value().end()) r.properties = *p;
      m.devices[it.key()] = r;
    }
  }
  return OkStatus();
}

// dslr, bands, files and recovered_files: what the capture holds.
Status parseContents(const JsonFields& top, Manifest& m) {
  if (const json* d = top.object("dslr")) {
    MVHSI_ASSIGN_OR_RETURN(m.dslr, parseDslr(top.child(*d, "dslr")));
  }
  MVHSI_ASSIGN_OR_RETURN(const json* bands, top.array("bands"));
  for (size_t i = 0; bands && i < bands->size(); ++i) {
    MVHSI_ASSIGN_OR_RETURN(BandEntry b,
                           parseBand(JsonFields((*bands)[i], top.source(), fmt::format("bands[{}]", i))));
    m.bands.push_back(std::move(b));
  }
  for (const char* key : {"files", "recovered_files"}) {
    MVHSI_ASSIGN_OR_RETURN(const json* list, top.array(key));
    std::vector<FileEntry>& out = std::string_view(key) == "files" ? m.files : m.recovered_files;
    for (size_t i = 0; list && i < list->size(); ++i) {
      MVHSI_ASSIGN_OR_RETURN(
          FileEntry f, parseFileEntry(JsonFields((*list)[i], top.source(), fmt::format("{}[{}]", key, i))));
      out.push_back(std::move(f));
    }
  }
  return OkStatus();
}

}  // namespace

StatusOr<FileEntry> parseFileEntry(const JsonFields& f) {
  FileEntry e;
  MVHSI_RETURN_IF_ERROR(f.require("path", e.path));
  MVHSI_RETURN_IF_ERROR(f.require("sha256", e.sha256));
  MVHSI_RETURN_IF_ERROR(f.get("bytes", e.bytes));
  MVHSI_RETURN_IF_ERROR(f.get("role", e.role));
  MVHSI_RETURN_IF_ERROR(f.get("corrupt", e.corrupt));
  return e;
}

StatusOr<Manifest> manifestFromJson(const json& j, std::string_view source) {
  if (!j.is_object()) return absl::InvalidArgumentError(fmt::format("{}: not a JSON object", source));
  const JsonFields top(j, source);
  Manifest m;
  MVHSI_RETURN_IF_ERROR(top.requireSchema(kManifestSchema, m.schema));
  MVHSI_RETURN_IF_ERROR(top.require("capture_id", m.capture_id));
  MVHSI_RETURN_IF_ERROR(top.getEnum("state", m.state, parseCaptureState, true));
  MVHSI_RETURN_IF_ERROR(top.get("error", m.error));
  MVHSI_RETURN_IF_ERROR(top.getEnum("kind", m.kind, parseCaptureKind));
  MVHSI_RETURN_IF_ERROR(top.get("subject_id", m.subject_id));
  MVHSI_RETURN_IF_ERROR(top.get("session_id", m.session_id));
  MVHSI_RETURN_IF_ERROR(top.get("notes", m.notes));
  MVHSI_RETURN_IF_ERROR(top.getEnum("mode", m.mode, parseSpectralMode));
  MVHSI_RETURN_IF_ERROR(top.get("started_at", m.started_at));
  MVHSI_RETURN_IF_ERROR(top.get("finished_at", m.finished_at));
  MVHSI_RETURN_IF_ERROR(top.get("references_from", m.references_from));
  MVHSI_RETURN_IF_ERROR(top.get("steps_total", m.steps_total));
  MVHSI_RETURN_IF_ERROR(top.get("steps_done", m.steps_done));
  MVHSI_RETURN_IF_ERROR(parseProvenance(top, m));
  MVHSI_RETURN_IF_ERROR(parseContents(top, m));
  return m;
}

StatusOr<Manifest> parseManifest(std::string_view text, std::string_view source, absl::StatusCode not_json) {
  MVHSI_ASSIGN_OR_RETURN(const json j, parseJsonText(text, source, not_json));
  return manifestFromJson(j, source);
}

StatusOr<Manifest> readManifest(const fs::path& dir, absl::StatusCode not_json) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return absl::NotFoundError(fmt::format("{}: no such capture directory", dir.string()));
  const fs::path path = dir / kManifestFile;
  if (!fs::exists(path, ec))
    return absl::NotFoundError(fmt::format(
        "{}: no manifest.json (not a capture directory, or the capture never started)", dir.string()));
  MVHSI_ASSIGN_OR_RETURN(std::string text, readFile(path));
  return parseManifest(text, path.string(), not_json);
}

}  // namespace mvhsi::capture
