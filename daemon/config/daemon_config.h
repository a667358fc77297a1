// SPDX-License-Identifier: Apache-2.0
// mvhsid's configuration: one YAML file (default daemon/config/sim-rig.yaml, installed as
// /etc/mvhsi/rig.yaml) with the rig (rig:, simulation:, devices: — drivers/rig/rig.h) and the daemon's own
// sections below. Every key is optional; docs/daemon.md is the reference. Errors name file, line, key and
// value.
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "core/capture/types.h"

namespace mvhsi::daemon {

using capture::SpectralMode;  // core/capture/types.h

struct SequencerConfig {
  std::vector<double> wavelengths_nm = {
      520, 540, 560, 576, 600};  // default band list (docs/oximetry.md: one band per isosbestic interval)
  double exposure_s = 0.2;       // default CCD exposure per band
  double exposure_min_s = 0.05;  // allowed per-band exposure range (paper: 0.05–1 s)
  double exposure_max_s = 1.0;
  SpectralMode mode = SpectralMode::Lctf;
  double ol490_bandwidth_nm = 2.0;     // FWHM of the OL490 band in ol490 mode
  double white_exposure_scale = 0.25;  // white-reference exposure = band exposure × this, unless given
  int max_wavelengths = 64;
  int frame_retries = 1;                // retries of a frame that timed out or arrived corrupt
  double frame_timeout_margin_s = 5.0;  // frame timeout = exposure + this
  double settle_timeout_s = 2.0;        // filter/light source must settle within this
  bool dslr_raw = false;                // also store the DSLR's raw mosaic
  // The trigger output wired to the CCD's trigger input: each exposure is started by a pulse on it
  // (hardware trigger) instead of a software trigger. Empty: software trigger.
  std::string trigger_line;
  double trigger_pulse_ms = 1.0;
};

struct StorageConfig {
  double reserve_mb = 200;  // free space kept in reserve beyond what a capture needs
};

struct ProcessingConfig {
  bool enabled = true;
  // argv; placeholders {capture_dir}, {out_dir}, {capture_id}, {data_root}, {rig}
  std::vector<std::string> command = defaultCommand();
  // The rig calibration (`mvhsi calibrate stereo` output) the 3-D half needs; empty = none (processing then
  // does oximetry only). The default command gets `--rig {rig}` when it is set (withRig()).
  std::filesystem::path rig;
  bool command_given = false;  // processing.command was in the config file
  double timeout_s = 600;
  int nice = 10;
  double kill_grace_s = 5;  // SIGTERM → SIGKILL delay on timeout/shutdown
  // The warm worker (processing_runner.h) that runs the default processing: argv, placeholder {rig}. Empty =
  // none: each capture starts `command`. parseDaemonConfig sets defaultWorkerCommand() unless
  // processing.command is given or processing.worker is false; applyProcessingRig adds `--rig {rig}`.
  std::vector<std::string> worker_command{};

  static std::vector<std::string> defaultCommand() {
    return {"mvhsi", "fuse", "{capture_dir}", "--out", "{out_dir}", "--progress", "json"};
  }
  static std::vector<std::string> defaultWorkerCommand() {
    return {"mvhsi", "fuse", "--serve", "--progress", "json"};
  }
};

// Sets the rig calibration (from processing.rig or mvhsid --rig) and checks it against the command: the file
// must be a readable regular file; the default command gains `--rig {rig}`; a command of the config file must
// use {rig} when a rig is set (else the calibration would be silently ignored) and must not use it without
// one. With processing disabled nothing reads the file, so nothing is checked.
Status applyProcessingRig(ProcessingConfig& config, const std::filesystem::path& rig);

struct PreviewConfig {
  double max_fps = 5;
  int max_side = 640;
  double ccd_exposure_s = 0.05;  // CCD live preview exposure
  int jpeg_quality = 80;
};

// The gRPC server: where it listens, how clients prove who they are (docs/security.md) and what it lets
// them hold. Paths from the config file are relative to its directory; mvhsid's options override them.
struct ServerConfig {
  std::string listen;  // "" = command-line default
  std::filesystem::path tls_cert, tls_key, tls_client_ca;
  std::filesystem::path tokens;     // bearer tokens (mvhsid token add); "" = none
  std::filesystem::path audit_log;  // "" = <data root>/audit.log (mvhsid fills it in)
  int max_streams = 256;            // server-streaming calls open at once, over all clients
  int max_streams_per_client = 64;  // … per principal (token name, certificate) or, without auth, per host
  double keepalive_s = 30;          // the server pings a connection this often to find dead peers …
  double keepalive_timeout_s = 10;  // … and drops it when a ping is not answered within this
  double idle_timeout_s = 300;      // a connection without calls is closed after this
  double handshake_timeout_s = 10;  // a connection that has not finished its (TLS) handshake by then
  int memory_mb = 256;              // gRPC's resource quota: buffers of every connection together
};

struct DaemonConfig {
  SequencerConfig sequencer;
  StorageConfig storage;
  ProcessingConfig processing;
  PreviewConfig preview;
  ServerConfig server;
  double time_scale = 1;  // time.scale: the clock runs this many times faster (simulated rigs only)
};

// The daemon's top-level sections (for buildRig's unknown-key check).
std::vector<std::string> daemonSections();

StatusOr<DaemonConfig> parseDaemonConfig(const YAML::Node& root, const std::string& file);

}  // namespace mvhsi::daemon
