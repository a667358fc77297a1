// SPDX-License-Identifier: Apache-2.0
// The manifest's writer (exact JSON; keys sorted by nlohmann's object map).
#include "core/capture/manifest.h"

#include <cctype>
#include <cstdio>
#include <ctime>

namespace mvhsi::capture {

using nlohmann::json;

std::string formatUtc(std::chrono::system_clock::time_point t) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms >= 0 ? ms / 1000 : (ms - 999) / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z", tm.tm_year + 1900, tm.tm_mon + 1,
                     tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, int(((ms % 1000) + 1000) % 1000));
}

std::optional<std::chrono::system_clock::time_point> parseUtc(std::string_view text) {
  std::tm tm{};
  int consumed = 0;
  const std::string t(text);
  if (std::sscanf(t.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d%n", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &tm.tm_hour,
                  &tm.tm_min, &tm.tm_sec, &consumed) != 6)
    return std::nullopt;
  std::string_view rest = text.substr(static_cast<size_t>(consumed));
  double fraction = 0;
  if (!rest.empty() && rest.front() == '.') {
    size_t digits = 1;
    while (digits < rest.size() && std::isdigit(static_cast<unsigned char>(rest[digits]))) ++digits;
    if (digits == 1) return std::nullopt;
    fraction = std::stod(std::string(rest.substr(0, digits)));
    rest.remove_prefix(digits);
  }
  if (rest != "Z" || tm.tm_mon < 1 || tm.tm_mon > 12 || tm.tm_mday < 1 || tm.tm_mday > 31 ||
      tm.tm_hour > 23 || tm.tm_min > 59 || tm.tm_sec > 60)
    return std::nullopt;
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  const std::time_t secs = timegm(&tm);
  return std::chrono::system_clock::from_time_t(secs) +
         std::chrono::duration_cast<std::chrono::system_clock::duration>(
             std::chrono::duration<double>(fraction));
}

std::optional<double> sweepMiddleOffsetS(const Manifest& m) {
  const auto start = parseUtc(m.started_at);
  if (!start || m.bands.empty()) return std::nullopt;
  double sum = 0;
  for (const BandEntry& b : m.bands) {
    const auto exposure_start = parseUtc(b.captured_at);
    if (!exposure_start) return std::nullopt;
    sum += std::chrono::duration<double>(*exposure_start - *start).count() + b.exposure_s / 2;
  }
  return sum / static_cast<double>(m.bands.size());
}

json toJson(const FileEntry& f) {
  json j = {{"path", f.path}, {"sha256", f.sha256}, {"bytes", f.bytes}, {"role", f.role}};
  if (f.corrupt) j["corrupt"] = true;
  return j;
}

namespace {

json dslrJson(const DslrEntry& d) {
  json j = {{"file", d.file},           {"iso", d.iso},
            {"shutter_s", d.shutter_s}, {"aperture_f", d.aperture_f},
            {"bit_depth", d.bit_depth}, {"width", d.width},
            {"height", d.height},       {"captured_at", d.captured_at}};
  if (!d.raw_file.empty()) {
    j["raw_file"] = d.raw_file;
    j["bayer_pattern"] = d.bayer_pattern;
  }
  return j;
}

json streamJson(const StreamRecord& s) {
  return {{"completed_frames", s.completed_frames},
          {"failed_frames", s.failed_frames},
          {"lost_frames", s.lost_frames},
          {"missing_packets", s.missing_packets},
          {"resent_packets", s.resent_packets}};
}

json bandJson(const BandEntry& b) {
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
  if (b.stream) e["stream"] = streamJson(*b.stream);
  if (b.white_stream) e["white_stream"] = streamJson(*b.white_stream);
  if (b.dark_stream) e["dark_stream"] = streamJson(*b.dark_stream);
  return e;
}

}  // namespace

json Manifest::toJson() const {
  json j;
  j["schema"] = schema;
  j["capture_id"] = capture_id;
  j["state"] = std::string(toString(state));
  j["error"] = error;
  j["kind"] = std::string(toString(kind));
  j["subject_id"] = subject_id;
  j["session_id"] = session_id;
  j["notes"] = notes;
  j["mode"] = std::string(toString(mode));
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
  if (dslr) j["dslr"] = dslrJson(*dslr);
  j["bands"] = json::array();
  for (const BandEntry& b : bands) j["bands"].push_back(bandJson(b));
  j["references_from"] = references_from;
  j["files"] = json::array();
  for (const FileEntry& f : files) j["files"].push_back(capture::toJson(f));
  if (!recovered_files.empty()) {
    j["recovered_files"] = json::array();
    for (const FileEntry& f : recovered_files) j["recovered_files"].push_back(capture::toJson(f));
  }
  j["steps_total"] = steps_total;
  j["steps_done"] = steps_done;
  return j;
}

std::string Manifest::dump() const { return toJson().dump(2) + "\n"; }

const FileEntry* Manifest::file(const std::string& path) const {
  for (const FileEntry& f : files)
    if (f.path == path) return &f;
  return nullptr;
}

}  // namespace mvhsi::capture
