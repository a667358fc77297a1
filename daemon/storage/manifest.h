// SPDX-License-Identifier: Apache-2.0
// manifest.json of a capture directory (schema mvhsi.capture/1, docs/capture-format.md): typed, with exact
// JSON round-tripping. The daemon writes it; core/ reads it.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::daemon {

inline constexpr const char* kManifestSchema = "mvhsi.capture/1";

// Capture states (manifest "state").
namespace state {
inline constexpr const char* kInProgress = "in_progress";
inline constexpr const char* kComplete = "complete";
inline constexpr const char* kIncomplete = "incomplete";  // interrupted by a crash; set by reconciliation
inline constexpr const char* kAborted = "aborted";
inline constexpr const char* kFailed = "failed";
}  // namespace state

struct FileEntry {
  std::string path{};    // relative to the capture directory
  std::string sha256{};  // hex
  uint64_t bytes = 0;
  std::string role{};    // "dslr" | "dslr_raw" | "band" | "white" | "dark"
  bool corrupt = false;  // set by reconciliation when the file is missing or its checksum differs
};

struct DslrEntry {
  std::string file{};
  std::string raw_file{};  // "" unless a raw mosaic was recorded
  std::string bayer_pattern{};
  int iso = 0;
  double shutter_s = 0;
  double aperture_f = 0;
  int bit_depth = 8;
  int width = 0, height = 0;
  std::string captured_at{};
};

struct BandEntry {
  int index = 0;
  double wavelength_nm = 0;
  double fwhm_nm = 0;
  double exposure_s = 0;
  double gain = 1;
  int binning = 1;
  int bit_depth = 12;
  std::string file;  // "" in a reference capture
  std::string captured_at;
  double sensor_temperature_c = 0;
  std::string white;  // relative path ("" when none); in the referenced capture when references_from is set
  double white_exposure_s = 0;
  double white_gain =
      0;  // camera gain of the white frame; 0 = not recorded (older manifests): `gain` applies
  std::string dark;
  double dark_exposure_s = 0;
  double dark_gain = 0;  // likewise for the dark frame
};

struct DeviceRecord {
  std::string backend, model, serial, firmware;
  nlohmann::json properties = nlohmann::json::object();
};

struct Manifest {
  std::string schema = kManifestSchema;
  std::string capture_id;
  std::string state = state::kInProgress;
  std::string error;
  std::string kind = "subject";  // "subject" | "reference"
  std::string subject_id, session_id, notes;
  std::string mode = "lctf";  // "lctf" | "ol490"
  struct {
    std::string name = "mvhsid", version, git;
  } software;
  struct {
    std::string name, config_sha256;
    std::string calibration_id, calibration_sha256;
  } rig;
  std::optional<std::pair<std::string, double>> scene;  // name, time_s (simulated rigs)
  struct {
    std::string id, stage;  // the protocol run and stage that took it ("" for a capture of its own)
  } run;
  std::string started_at, finished_at;
  std::map<std::string, DeviceRecord> devices;
  std::optional<DslrEntry> dslr;
  std::vector<BandEntry> bands;
  std::string references_from;
  std::vector<FileEntry> files;
  // Complete files found after a crash that the last manifest did not list yet; their checksum was
  // computed at recovery, not when written.
  std::vector<FileEntry> recovered_files;
  int steps_total = 0;  // planned steps (dslr, bands, whites, darks)
  int steps_done = 0;

  nlohmann::json toJson() const;
  std::string dump() const;  // pretty JSON + newline
  // InvalidArgument naming the field for a malformed manifest.
  static StatusOr<Manifest> fromJson(const nlohmann::json& j);
  static StatusOr<Manifest> parse(const std::string& text);

  const FileEntry* file(const std::string& path) const;
};

// "2026-12-14T17:11:20.123Z"
std::string formatUtc(std::chrono::system_clock::time_point t);

}  // namespace mvhsi::daemon
