// SPDX-License-Identifier: Apache-2.0
// manifest.json of a capture directory (schema mvhsi.capture/1, docs/capture-format.md and
// docs/schema/mvhsi.capture-1.schema.json): its types, its writer and its one reader. The daemon writes it;
// the daemon and core/ read it through readManifest/parseManifest, which read every version the project
// has written.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"
#include "core/capture/types.h"

namespace mvhsi::capture {

inline constexpr const char* kManifestSchema = "mvhsi.capture/1";
inline constexpr const char* kManifestFile = "manifest.json";

struct FileEntry {
  std::string path{};    // relative to the capture directory
  std::string sha256{};  // hex
  uint64_t bytes = 0;
  std::string role{};    // "dslr" | "dslr_raw" | "band" | "white" | "dark"
  bool corrupt = false;  // set by reconciliation when the file is missing or its checksum differs
};

// A files[] entry as written in manifest.json and results.json.
nlohmann::json toJson(const FileEntry& f);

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

// A CCD frame's stream statistics as of that frame, over the acquisition that took it (the sequencer starts
// one per frame): what a GigE Vision / USB3 Vision stream reports (drivers' Frame.stream). Absent in
// manifests written before they were recorded.
struct StreamRecord {
  uint64_t completed_frames = 0;
  uint64_t failed_frames = 0;  // arrived damaged
  uint64_t lost_frames = 0;    // never delivered
  uint64_t missing_packets = 0;
  uint64_t resent_packets = 0;
  bool operator==(const StreamRecord&) const = default;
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
  double white_exposure_s = 0;  // 0 = not recorded: the band's exposure applies
  double white_gain = 0;        // camera gain of the white frame; 0 = not recorded (older manifests)
  std::string dark;
  double dark_exposure_s = 0;  // a manifest without it: the band's exposure (set so by the reader)
  double dark_gain = 0;        // likewise for the dark frame
  // The stream statistics of the band's, the white's and the dark's frame (none for frames of a referenced
  // capture, which keeps its own).
  std::optional<StreamRecord> stream, white_stream, dark_stream;

  // The settings the white and dark frames were taken with. Manifests written before white_gain/dark_gain
  // existed lack them: then the band's `gain` applies, which in a reference capture is the white's.
  double whiteExposure() const { return white_exposure_s > 0 ? white_exposure_s : exposure_s; }
  double whiteGain() const { return white_gain > 0 ? white_gain : gain; }
  double darkGain() const { return dark_gain > 0 ? dark_gain : gain; }
};

struct DeviceRecord {
  std::string backend, model, serial, firmware;
  nlohmann::json properties = nlohmann::json::object();
};

struct Manifest {
  std::string schema = kManifestSchema;
  std::string capture_id;
  CaptureState state = CaptureState::InProgress;
  std::string error;
  CaptureKind kind = CaptureKind::Subject;
  std::string subject_id, session_id, notes;
  SpectralMode mode = SpectralMode::Lctf;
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

  const FileEntry* file(const std::string& path) const;
};

// The one reader. Messages start with `source` (the file's name or path). InvalidArgument naming the field
// for JSON that is not a manifest of this schema; for text that is not JSON at all the code is `not_json`:
// InvalidArgument for input a user hands in, DataLoss for a file the caller wrote itself (the daemon's own
// manifests are written atomically, so one that does not parse was damaged).
StatusOr<Manifest> manifestFromJson(const nlohmann::json& j, std::string_view source = kManifestFile);
StatusOr<Manifest> parseManifest(std::string_view text, std::string_view source = kManifestFile,
                                 absl::StatusCode not_json = absl::StatusCode::kInvalidArgument);
// <capture_dir>/manifest.json: NotFound naming the directory when it or its manifest is missing.
StatusOr<Manifest> readManifest(const std::filesystem::path& capture_dir,
                                absl::StatusCode not_json = absl::StatusCode::kInvalidArgument);

// "2026-12-14T17:11:20.123Z"
std::string formatUtc(std::chrono::system_clock::time_point t);
// The inverse (fractional seconds optional); nullopt for anything else.
std::optional<std::chrono::system_clock::time_point> parseUtc(std::string_view text);

// Seconds from the capture's start to the middle of its spectral sweep: the mean over the bands of each
// exposure's middle (a band's captured_at is the start of its exposure). A cube is not taken at one instant
// (five bands take ~2 s while StO2 may change 5 %/s), and its StO2 stands for that time. Nullopt without
// bands or with timestamps that do not parse.
std::optional<double> sweepMiddleOffsetS(const Manifest& m);

}  // namespace mvhsi::capture
