// SPDX-License-Identifier: Apache-2.0
#include "daemon/config/daemon_config.h"

#include <unistd.h>

#include "drivers/rig/param_reader.h"

namespace mvhsi::daemon {

using drivers::ParamReader;

std::vector<std::string> daemonSections() {
  return {"sequencer", "storage", "processing", "preview", "server", "time"};
}

namespace {

Status readNumberList(ParamReader& p, const std::string& key, std::vector<double>& out, double lo,
                      double hi) {
  const YAML::Node n = p.raw(key);
  if (!n || n.IsNull()) return OkStatus();
  if (!n.IsSequence() || n.size() == 0) {
    p.fail(key, "must be a non-empty list of numbers");
    return p.status();
  }
  std::vector<double> v;
  for (const auto& e : n) {
    double x = 0;
    try {
      x = e.as<double>();
    } catch (const YAML::Exception&) {
      p.fail(key, fmt::format("must be a list of numbers, got '{}'", e.IsScalar() ? e.Scalar() : "…"));
      return p.status();
    }
    if (x < lo || x > hi) {
      p.fail(key, fmt::format("values must lie in [{}, {}], got {}", lo, hi, x));
      return p.status();
    }
    v.push_back(x);
  }
  out = v;
  return OkStatus();
}

bool usesRigPlaceholder(const std::vector<std::string>& command) {
  for (const auto& a : command)
    if (a.find("{rig}") != std::string::npos) return true;
  return false;
}

}  // namespace

Status applyProcessingRig(ProcessingConfig& config, const std::filesystem::path& rig) {
  namespace fs = std::filesystem;
  config.rig = rig;
  if (!config.enabled) return OkStatus();  // nothing will read it (mvhsid --no-processing)
  const bool uses = usesRigPlaceholder(config.command);
  if (rig.empty()) {
    if (uses)
      return absl::InvalidArgumentError(
          "processing.command uses {rig} but no rig calibration is set (processing.rig or mvhsid --rig)");
    return OkStatus();
  }
  std::error_code ec;
  if (!fs::is_regular_file(rig, ec))
    return absl::NotFoundError(
        fmt::format("rig calibration {} {} (make one with `mvhsi calibrate stereo`, docs/reconstruction.md)",
                    rig.string(), fs::exists(rig, ec) ? "is not a regular file" : "does not exist"));
  if (::access(rig.c_str(), R_OK) != 0)
    return absl::PermissionDeniedError(
        fmt::format("rig calibration {} is not readable by mvhsid", rig.string()));
  if (uses) return OkStatus();
  if (config.command_given)
    return absl::InvalidArgumentError(
        fmt::format("a rig calibration is set ({}) but processing.command does not use {{rig}}: add "
                    "\"--rig\", \"{{rig}}\" "
                    "to the command (or drop processing.command to use the default)",
                    rig.string()));
  config.command.push_back("--rig");
  config.command.push_back("{rig}");
  if (!config.worker_command.empty()) {
    config.worker_command.push_back("--rig");
    config.worker_command.push_back("{rig}");
  }
  return OkStatus();
}

StatusOr<DaemonConfig> parseDaemonConfig(const YAML::Node& root, const std::string& file) {
  DaemonConfig c;
  ParamReader top(root, file, "");
  {
    ParamReader p = top.child("sequencer");
    SequencerConfig& s = c.sequencer;
    MVHSI_RETURN_IF_ERROR(readNumberList(p, "wavelengths_nm", s.wavelengths_nm, 200, 2500));
    s.exposure_min_s = p.number("exposure_min_s", s.exposure_min_s, 1e-6, 3600);
    s.exposure_max_s = p.number("exposure_max_s", s.exposure_max_s, 1e-6, 3600);
    if (s.exposure_max_s < s.exposure_min_s)
      p.fail("exposure_max_s",
             fmt::format("must be ≥ exposure_min_s ({}), got {}", s.exposure_min_s, s.exposure_max_s));
    s.exposure_s = p.number("exposure_s", s.exposure_s, s.exposure_min_s, s.exposure_max_s);
    const std::string mode = p.text("mode", "lctf", {"lctf", "ol490"});
    s.mode = mode == "ol490" ? SpectralMode::Ol490 : SpectralMode::Lctf;
    s.ol490_bandwidth_nm = p.number("ol490_bandwidth_nm", s.ol490_bandwidth_nm, 0.1, 100);
    s.white_exposure_scale = p.number("white_exposure_scale", s.white_exposure_scale, 0.001, 10);
    s.max_wavelengths = int(p.integer("max_wavelengths", s.max_wavelengths, 1, 1000));
    s.frame_retries = int(p.integer("frame_retries", s.frame_retries, 0, 10));
    s.frame_timeout_margin_s = p.number("frame_timeout_margin_s", s.frame_timeout_margin_s, 0.01, 600);
    s.settle_timeout_s = p.number("settle_timeout_s", s.settle_timeout_s, 0.001, 600);
    s.dslr_raw = p.flag("dslr_raw", s.dslr_raw);
    s.trigger_line = p.text("trigger_line", s.trigger_line);
    s.trigger_pulse_ms = p.number("trigger_pulse_ms", s.trigger_pulse_ms, 0.001, 1000);
    MVHSI_RETURN_IF_ERROR(p.finish());
  }
  {
    ParamReader p = top.child("storage");
    c.storage.reserve_mb = p.number("reserve_mb", c.storage.reserve_mb, 0, 1e7);
    MVHSI_RETURN_IF_ERROR(p.finish());
  }
  {
    ParamReader p = top.child("processing");
    ProcessingConfig& pc = c.processing;
    pc.enabled = p.flag("enabled", pc.enabled);
    if (p.has("command")) {
      const YAML::Node n = p.raw("command");
      if (!n.IsSequence() || n.size() == 0) {
        p.fail("command",
               "must be a non-empty list: [program, arg, …] with {capture_dir} and {out_dir} placeholders");
      } else {
        pc.command.clear();
        for (const auto& e : n) {
          if (!e.IsScalar()) {
            p.fail("command", "every element must be a single string");
            break;
          }
          pc.command.push_back(e.Scalar());
        }
        pc.command_given = true;
      }
    }
    // Kept as written; mvhsid resolves a relative path against the config file's directory.
    pc.rig = p.text("rig", "");
    pc.timeout_s = p.number("timeout_s", pc.timeout_s, 0.1, 7 * 24 * 3600.0);
    pc.nice = int(p.integer("nice", pc.nice, 0, 19));
    pc.kill_grace_s = p.number("kill_grace_s", pc.kill_grace_s, 0, 600);
    if (p.flag("worker", true) && !pc.command_given)
      pc.worker_command = ProcessingConfig::defaultWorkerCommand();
    MVHSI_RETURN_IF_ERROR(p.finish());
  }
  {
    ParamReader p = top.child("preview");
    c.preview.max_fps = p.number("max_fps", c.preview.max_fps, 0.1, 30);
    c.preview.max_side = int(p.integer("max_side", c.preview.max_side, 16, 4096));
    c.preview.ccd_exposure_s = p.number("ccd_exposure_s", c.preview.ccd_exposure_s, 1e-5, 10);
    c.preview.jpeg_quality = int(p.integer("jpeg_quality", c.preview.jpeg_quality, 10, 100));
    MVHSI_RETURN_IF_ERROR(p.finish());
  }
  {
    ParamReader p = top.child("server");
    ServerConfig& sc = c.server;
    sc.listen = p.text("listen", "");
    sc.tls_cert = p.text("tls_cert", "");
    sc.tls_key = p.text("tls_key", "");
    sc.tls_client_ca = p.text("tls_client_ca", "");
    sc.tokens = p.text("tokens", "");
    sc.audit_log = p.text("audit_log", "");
    sc.max_streams = int(p.integer("max_streams", sc.max_streams, 1, 100000));
    sc.max_streams_per_client =
        int(p.integer("max_streams_per_client", sc.max_streams_per_client, 1, 100000));
    if (sc.max_streams_per_client > sc.max_streams)
      p.fail("max_streams_per_client",
             fmt::format("must be ≤ max_streams ({}), got {}", sc.max_streams, sc.max_streams_per_client));
    sc.keepalive_s = p.number("keepalive_s", sc.keepalive_s, 1, 24 * 3600.0);
    sc.keepalive_timeout_s = p.number("keepalive_timeout_s", sc.keepalive_timeout_s, 1, 3600);
    sc.idle_timeout_s = p.number("idle_timeout_s", sc.idle_timeout_s, 1, 7 * 24 * 3600.0);
    sc.handshake_timeout_s = p.number("handshake_timeout_s", sc.handshake_timeout_s, 0.1, 600);
    sc.memory_mb = int(p.integer("memory_mb", sc.memory_mb, 16, 65536));
    MVHSI_RETURN_IF_ERROR(p.finish());
  }
  {
    ParamReader p = top.child("time");
    c.time_scale = p.number("scale", c.time_scale, 0.001, 10000);
    MVHSI_RETURN_IF_ERROR(p.finish());
  }
  return c;
}

}  // namespace mvhsi::daemon
