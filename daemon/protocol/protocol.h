// SPDX-License-Identifier: Apache-2.0
// A protocol: a timed series of captures as data (schema mvhsi.protocol/1, docs/protocols.md). Named stages,
// each with a length (a duration or a capture count), a cadence (every N s or as fast as the rig allows), the
// capture parameters, an operator prompt acknowledged before it starts, and its rules: whether its clock may
// be held (resumable) and which suspenders watch it. The runner (protocol_runner.h) executes it; parsing and
// validation (protocol_file.cpp) name the file, line and key of every error.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"
#include "daemon/config/daemon_config.h"

namespace mvhsi::daemon::protocol {

inline constexpr const char* kProtocolSchema = "mvhsi.protocol/1";

// What one capture of a stage holds.
enum class Content {
  Full,  // the DSLR's five-view shot, then the spectral cube
  Cube,  // the spectral cube only (faster: no DSLR transfer, no surface)
};
std::string_view toString(Content content);

enum class StageKind {
  Subject,    // captures of the subject
  Reference,  // white + dark frames (white tile under the tube); later stages use them
};
std::string_view toString(StageKind kind);

enum class SuspenderKind { DeviceLost, AmbientLight, Motion };
std::string_view toString(SuspenderKind kind);
std::optional<SuspenderKind> parseSuspenderKind(std::string_view text);

struct CaptureSpec {
  std::vector<double> wavelengths_nm;  // empty: the daemon's default list
  std::vector<double> exposures_s;     // empty: the daemon's default; one value: every band; else per band
  std::optional<SpectralMode> mode;    // empty: the daemon's default
  Content content = Content::Full;
};

// A suspender's settings (protocol level); a stage lists which of them watch it.
struct DeviceLostSettings {
  double check_interval_s = 2;  // how often a lost device is looked for while suspended
};
struct AmbientLightSettings {
  double trip_dn = 150;     // mean level of a dark probe frame (lights off) above which the run suspends
  double resume_dn = 100;   // … and below which it resumes (hysteresis: resume < trip)
  double exposure_s = 0.1;  // the probe frame's exposure
  double check_interval_s = 2;
};
struct MotionSettings {
  double trip_px = 3;    // shift between consecutive probe frames (CCD px) above which the run suspends
  double resume_px = 1;  // … and below which (for `settle_count` probes in a row) it resumes
  int settle_count = 2;
  double wavelength_nm = 0;  // probe band (0: the stage's first wavelength)
  double exposure_s = 0;     // probe exposure (0: that band's exposure)
  double check_interval_s = 2;
};
struct SuspenderSettings {
  DeviceLostSettings device_lost;
  AmbientLightSettings ambient_light;
  MotionSettings motion;
};

// A region processing summarises per capture (besides the whole valid region, always reported as "valid").
struct Roi {
  std::string name;
  std::string frame = "centre_view";  // "centre_view" (DSLR centre-view pixels) | "ccd"
  std::vector<std::pair<double, double>> polygon;
};

// What a simulated rig loads (scene and parameters) when the run or a stage starts; ignored on real rigs.
struct SceneSetup {
  std::string scene;
  std::map<std::string, std::string> params;
};

struct Stage {
  std::string name;
  StageKind kind = StageKind::Subject;
  std::optional<double> duration_s;  // exactly one of duration_s and count
  std::optional<int> count;
  std::optional<double> cadence_s;  // empty: as fast as the rig allows
  CaptureSpec capture;
  std::string prompt;     // acknowledged by an operator before the stage starts ("" = none)
  bool resumable = true;  // false: its clock cannot be held (pause aborts the run)
  std::set<SuspenderKind> suspenders;
  std::optional<SceneSetup> simulation;
  int line = 0;  // where it starts in the file (messages)
};

struct Protocol {
  std::string schema = kProtocolSchema;
  std::string name;
  std::string title;
  std::string description;
  SuspenderSettings suspenders;
  std::vector<Roi> rois;
  std::optional<SceneSetup> simulation;
  std::vector<Stage> stages;
  std::string source;  // the file's text as given (kept with the run)
  std::string file;    // the name it was read from (messages)
  std::string sha256;  // of `source`

  // Planned captures (count stages, and duration stages at their cadence; as-fast-as-possible duration
  // stages count 0) and planned length of the stage clocks, excluding prompts.
  int plannedCaptures() const;
  double plannedDurationS() const;
  const Stage* stage(std::string_view name) const;
};

// Parses and validates protocol text. `file` names it in messages: "occlusion.yaml:12: stages[1].cadence_s
// must be > 0, got -5". InvalidArgument for every malformed or inconsistent protocol.
StatusOr<Protocol> parseProtocol(const std::string& text, const std::string& file);

// Captures a stage of `duration_s` at `cadence_s` plans: one at every multiple of the cadence before the end.
int plannedCount(double duration_s, double cadence_s);

}  // namespace mvhsi::daemon::protocol
