// SPDX-License-Identifier: Apache-2.0
#include "daemon/sequencer/sequencer.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "mvhsi/version.h"

namespace mvhsi::daemon {

using drivers::DeviceState;
using drivers::simulation::Target;
using Code = absl::StatusCode;
namespace fs = std::filesystem;

std::string_view toString(StepKind kind) {
  switch (kind) {
    case StepKind::Dslr:
      return "dslr";
    case StepKind::Band:
      return "band";
    case StepKind::White:
      return "white";
    case StepKind::Dark:
      return "dark";
  }
  return "?";
}

void CaptureControl::abort(const std::string& reason) {
  {
    std::lock_guard lock(mutex_);
    if (reason_.empty()) reason_ = reason;
  }
  abort_.request_stop();
}

void CaptureControl::stopAfterStep(const std::string& reason) {
  {
    std::lock_guard lock(mutex_);
    if (reason_.empty()) reason_ = reason;
  }
  stop_.store(true);
}

std::string CaptureControl::reason() const {
  std::lock_guard lock(mutex_);
  return reason_;
}

namespace {

std::string nmLabel(double nm) {
  return std::abs(nm - std::round(nm)) < 1e-9 ? fmt::format("{:.0f}", nm) : fmt::format("{:g}", nm);
}

std::string frameFile(StepKind kind, int band, double nm) {
  switch (kind) {
    case StepKind::Dslr:
      return "dslr/multiview.tiff";
    case StepKind::Band:
      return fmt::format("spectral/band_{:02}_{}nm.tiff", band, nmLabel(nm));
    case StepKind::White:
      return fmt::format("reference/white_{:02}_{}nm.tiff", band, nmLabel(nm));
    case StepKind::Dark:
      return fmt::format("reference/dark_{:02}_{}nm.tiff", band, nmLabel(nm));
  }
  return "";
}

std::string tiffDateTime(Clock::WallTime t) {
  const std::string iso = formatUtc(t);  // 2026-12-14T17:11:20.123Z → 2026:12:14 17:11:20
  std::string d = iso.substr(0, 19);
  d[4] = ':';
  d[7] = ':';
  d[10] = ' ';
  return d;
}

nlohmann::json propertiesJson(const drivers::Device& d) {
  nlohmann::json props = nlohmann::json::object();
  for (const auto& desc : d.properties().list()) {
    auto v = d.properties().get(desc.name);
    if (!v.ok()) continue;
    std::visit([&](const auto& x) { props[desc.name] = x; }, *v);
  }
  return props;
}

// Reconnects a device that was closed, disconnected or in error (a replugged camera works again).
Status ensureOpen(drivers::Device* d) {
  if (d->state() == DeviceState::Ready || d->state() == DeviceState::Busy) return OkStatus();
  Status st = d->open();
  if (!st.ok())
    return Status(Code::kUnavailable,
                  fmt::format("{} is {} and could not be reopened ({}); check its cable and power",
                              d->info().id, drivers::toString(d->state()), messageOf(st)));
  return OkStatus();
}

// Bands closer than the spectral device resolves image the same band twice (540 and 540.0001 nm).
Status checkBandSpacing(std::vector<double> nm, double resolution_nm, std::string_view device) {
  std::sort(nm.begin(), nm.end());
  for (size_t i = 1; i < nm.size(); ++i) {
    if (nm[i] == nm[i - 1])
      return absl::InvalidArgumentError(fmt::format("wavelength {} nm is listed twice", nm[i]));
    if (nm[i] - nm[i - 1] < resolution_nm)
      return absl::InvalidArgumentError(
          fmt::format("wavelengths {} and {} nm are closer than the {} resolution of {} nm: they would image "
                      "the same band",
                      nm[i - 1], nm[i], device, resolution_nm));
  }
  return OkStatus();
}

// The reference capture `id` a capture takes its white/dark frames from: a complete reference capture, in
// the same mode, with a white frame at every wavelength. `id` becomes a path: a capture id or nothing.
StatusOr<Manifest> referenceFor(const CaptureStore& store, const std::string& id, SpectralMode mode,
                                const std::vector<double>& wavelengths_nm) {
  if (!isValidCaptureId(id))
    return absl::InvalidArgumentError("references_from is not a capture id (YYYYMMDDTHHMMSSZ-xxxxxx)");
  auto ref = store.readManifest(id);
  if (!ref.ok()) {
    if (ref.status().code() == Code::kNotFound)
      return absl::NotFoundError(
          fmt::format("reference capture {} not found (mvhsictl list --kind reference)", id));
    return ref.status();
  }
  if (ref->kind != "reference")
    return absl::FailedPreconditionError(
        fmt::format("capture {} is a {} capture, not a reference capture (mvhsictl list --kind reference)",
                    id, ref->kind));
  if (ref->state != state::kComplete)
    return absl::FailedPreconditionError(
        fmt::format("reference capture {} is {}, not complete; take a new one", id, ref->state));
  if (ref->mode != toString(mode))
    return absl::FailedPreconditionError(fmt::format(
        "reference capture {} was taken in {} mode, this capture is {}", id, ref->mode, toString(mode)));
  for (double nm : wavelengths_nm) {
    bool found = false;
    for (const BandEntry& b : ref->bands)
      found = found || (std::abs(b.wavelength_nm - nm) < 0.01 && !b.white.empty());
    if (!found) {
      std::string have;
      for (const BandEntry& b : ref->bands) have += (have.empty() ? "" : ", ") + nmLabel(b.wavelength_nm);
      return absl::FailedPreconditionError(
          fmt::format("reference capture {} has no white frame at {} nm (it has {}); take a reference with "
                      "these wavelengths",
                      id, nmLabel(nm), have));
    }
  }
  return ref;
}

}  // namespace

struct Sequencer::Run {
  const CapturePlan& plan;
  CaptureControl& control;
  const ProgressCallback& progress;
  Manifest manifest{};
  Target target = Target::Scene;
  bool lights_off = false;
  std::vector<std::pair<drivers::LightSource*, bool>> lights_before{};  // output state to restore
  int step_index = 0;
};

Sequencer::Sequencer(RigDevices devices, CaptureStore& store, Catalogue* catalogue, SequencerConfig config,
                     uint64_t reserve_bytes, Clock& clock, std::shared_ptr<spdlog::logger> logger)
    : devices_(std::move(devices)),
      store_(store),
      catalogue_(catalogue),
      config_(std::move(config)),
      reserve_bytes_(reserve_bytes),
      clock_(clock),
      log_(std::move(logger)) {}

StatusOr<CapturePlan> Sequencer::plan(const CaptureRequest& req) {
  CapturePlan p;
  p.request = req;
  p.kind = req.kind.empty() ? "subject" : req.kind;
  if (p.kind != "subject" && p.kind != "reference")
    return absl::InvalidArgumentError(
        fmt::format("capture kind '{}' unknown (use subject or reference)", req.kind));
  p.mode = req.mode.value_or(config_.mode);
  bool white = req.white, dark = req.dark;
  if (p.kind == "reference") {
    if (!white && !dark) white = dark = true;  // a reference capture is white + dark unless told otherwise
    if (!req.references_from.empty())
      return absl::InvalidArgumentError("a reference capture cannot itself use --references");
  }
  if (!req.references_from.empty() && (white || dark))
    return absl::InvalidArgumentError(
        "choose either white/dark frames in this capture or --references to an earlier reference capture, "
        "not both");

  // Devices the mode needs.
  if (!devices_.ccd)
    return absl::FailedPreconditionError(
        "the rig config has no 'ccd' device: a capture needs the spectral camera");
  if (p.kind == "subject" && !devices_.dslr)
    return absl::FailedPreconditionError(
        "the rig config has no 'dslr' device: a subject capture starts with the multiview shot");
  double lo = 0, hi = 0, resolution_nm = 0;
  if (p.mode == SpectralMode::Lctf) {
    if (!devices_.lctf)
      return absl::FailedPreconditionError(
          "lctf mode needs a tunable filter: the rig config has no 'lctf' device (or use --mode ol490)");
    if (!devices_.lamp)
      return absl::FailedPreconditionError(
          "lctf mode needs a broadband lamp: the rig config has no 'lamp' device (or use --mode ol490)");
    lo = devices_.lctf->range().min_nm;
    hi = devices_.lctf->range().max_nm;
    p.fwhm_nm = devices_.lctf->range().fwhm_nm;
    resolution_nm = p.fwhm_nm;  // a fixed passband: its width is what the filter resolves
  } else {
    if (!devices_.ol490)
      return absl::FailedPreconditionError(
          "ol490 mode needs a tunable light source: the rig config has no 'ol490' device (or use --mode "
          "lctf)");
    if (!devices_.ol490->range().tunable)
      return absl::FailedPreconditionError("ol490 mode: the 'ol490' device is not tunable");
    lo = devices_.ol490->range().min_nm;
    hi = devices_.ol490->range().max_nm;
    p.fwhm_nm = std::max(config_.ol490_bandwidth_nm, devices_.ol490->range().resolution_nm);
    resolution_nm = devices_.ol490->range().resolution_nm;
  }
  if (white && p.kind == "subject" && !devices_.place_target)
    return absl::FailedPreconditionError(
        "this rig cannot put the white tile under the tube by itself: take the white/dark frames as a "
        "separate "
        "reference capture with the tile in place, then capture with --references <that id>");

  // Bands and exposures.
  p.wavelengths_nm = req.wavelengths_nm.empty() ? config_.wavelengths_nm : req.wavelengths_nm;
  const size_t n = p.wavelengths_nm.size();
  if (n == 0 || int(n) > config_.max_wavelengths)
    return absl::InvalidArgumentError(
        fmt::format("need 1 to {} wavelengths, got {}", config_.max_wavelengths, n));
  const char* device = p.mode == SpectralMode::Lctf ? "LCTF's" : "OL490's";
  for (double nm : p.wavelengths_nm)
    if (!std::isfinite(nm) || nm < lo || nm > hi)
      return absl::OutOfRangeError(
          fmt::format("wavelength {} nm is outside the {} range [{}, {}] nm", nm, device, lo, hi));
  MVHSI_RETURN_IF_ERROR(checkBandSpacing(p.wavelengths_nm, resolution_nm, device));
  auto expand = [&](const std::vector<double>& given, double fallback, const char* what,
                    std::vector<double>& out) -> Status {
    if (given.empty()) {
      out.assign(n, fallback);
    } else if (given.size() == 1) {
      out.assign(n, given[0]);
    } else if (given.size() == n) {
      out = given;
    } else {
      return absl::InvalidArgumentError(fmt::format(
          "{} {} values for {} wavelengths: give one value or one per wavelength", given.size(), what, n));
    }
    for (size_t i = 0; i < n; ++i)
      if (!(out[i] >= config_.exposure_min_s && out[i] <= config_.exposure_max_s))
        return absl::OutOfRangeError(fmt::format(
            "{} {} s for {} nm is outside the allowed {}–{} s (sequencer.exposure_min_s / exposure_max_s)",
            what, out[i], p.wavelengths_nm[i], config_.exposure_min_s, config_.exposure_max_s));
    return OkStatus();
  };
  MVHSI_RETURN_IF_ERROR(expand(req.exposures_s, config_.exposure_s, "exposure", p.exposures_s));
  std::vector<double> scaled;
  for (double e : p.exposures_s)
    scaled.push_back(std::max(config_.exposure_min_s, e * config_.white_exposure_scale));
  if (req.white_exposures_s.empty()) {
    p.white_exposures_s = scaled;
  } else {
    MVHSI_RETURN_IF_ERROR(expand(req.white_exposures_s, 0, "white exposure", p.white_exposures_s));
  }
  p.dslr_raw = req.dslr_raw.value_or(config_.dslr_raw);

  if (!req.references_from.empty()) {
    MVHSI_ASSIGN_OR_RETURN(Manifest ref, referenceFor(store_, req.references_from, p.mode, p.wavelengths_nm));
    p.reference = std::move(ref);
  }

  // Steps.
  if (p.kind == "subject") p.steps.push_back({StepKind::Dslr, -1, 0, 0, frameFile(StepKind::Dslr, -1, 0)});
  for (size_t i = 0; i < n && p.kind == "subject"; ++i)
    p.steps.push_back({StepKind::Band, int(i), p.wavelengths_nm[i], p.exposures_s[i],
                       frameFile(StepKind::Band, int(i), p.wavelengths_nm[i])});
  for (size_t i = 0; i < n && white; ++i)
    p.steps.push_back({StepKind::White, int(i), p.wavelengths_nm[i], p.white_exposures_s[i],
                       frameFile(StepKind::White, int(i), p.wavelengths_nm[i])});
  for (size_t i = 0; i < n && dark; ++i)
    p.steps.push_back({StepKind::Dark, int(i), p.wavelengths_nm[i], p.exposures_s[i],
                       frameFile(StepKind::Dark, int(i), p.wavelengths_nm[i])});

  // Devices must answer; a replugged one is reopened.
  std::vector<drivers::Device*> needed = {devices_.ccd};
  if (p.kind == "subject") needed.push_back(devices_.dslr);
  if (p.mode == SpectralMode::Lctf) {
    needed.push_back(devices_.lctf);
    needed.push_back(devices_.lamp);
  } else {
    needed.push_back(devices_.ol490);
  }
  for (drivers::Device* d : needed) MVHSI_RETURN_IF_ERROR(ensureOpen(d));

  // Disk space: every frame at full size plus TIFF/manifest overhead.
  const drivers::FrameSettings s = devices_.ccd->settings();
  const cv::Size roi = s.roi.empty() ? devices_.ccd->sensorSize() : s.roi.size();
  const uint64_t frame_bytes = uint64_t(roi.width / s.binning) * uint64_t(roi.height / s.binning) * 2;
  for (const CaptureStep& step : p.steps) {
    if (step.kind == StepKind::Dslr) {
      const cv::Size sz = devices_.dslr->imageSize();
      const uint64_t px = uint64_t(sz.width) * uint64_t(sz.height);
      p.estimated_bytes += px * 3 * 2;  // 16-bit worst case
      if (p.dslr_raw) p.estimated_bytes += px * 2;
    } else {
      p.estimated_bytes += frame_bytes;
    }
    p.estimated_bytes += 64 * 1024;
  }
  MVHSI_RETURN_IF_ERROR(store_.checkFreeSpace(p.estimated_bytes, reserve_bytes_));
  p.id = makeCaptureId(clock_.wallNow());
  return p;
}

template <typename F>
auto Sequencer::withRetries(Run& r, const CaptureStep& step, F&& f) -> decltype(f()) {
  for (int attempt = 0;; ++attempt) {
    auto result = f();
    if (result.ok() || attempt >= config_.frame_retries || r.control.token().stop_requested()) return result;
    const Code code = result.status().code();
    if (code != Code::kDataLoss && code != Code::kDeadlineExceeded) return result;
    const std::string why = messageOf(result.status());
    log_->warn("capture {}: {} step {}: {}; retrying", r.plan.id, toString(step.kind), r.step_index, why);
    ProgressEvent ev;
    ev.type = ProgressEvent::Type::Retrying;
    ev.capture_id = r.plan.id;
    ev.step = r.step_index;
    ev.total_steps = int(r.plan.steps.size());
    ev.step_kind = step.kind;
    ev.wavelength_nm = step.wavelength_nm;
    ev.exposure_s = step.exposure_s;
    ev.message = fmt::format("retrying after: {}", why);
    ev.time = clock_.wallNow();
    r.progress(ev);
  }
}

Status Sequencer::tune(Run& r, double nm) {
  const auto timeout = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::duration<double>(config_.settle_timeout_s));
  if (r.plan.mode == SpectralMode::Lctf) {
    MVHSI_RETURN_IF_ERROR(devices_.lctf->setWavelength(nm));
    return devices_.lctf->waitSettled(timeout, r.control.token());
  }
  MVHSI_RETURN_IF_ERROR(devices_.ol490->setBand(nm, r.plan.fwhm_nm));
  MVHSI_ASSIGN_OR_RETURN(bool on, devices_.ol490->outputOn());
  if (!on) MVHSI_RETURN_IF_ERROR(devices_.ol490->setOutput(true));
  return devices_.ol490->waitSettled(timeout, r.control.token());
}

StatusOr<drivers::Frame> Sequencer::exposeCcd(Run& r, const CaptureStep& step, double exposure_s) {
  drivers::FrameSettings s = devices_.ccd->settings();
  s.exposure_s = exposure_s;
  s.trigger = drivers::TriggerMode::Software;
  MVHSI_RETURN_IF_ERROR(devices_.ccd->configure(s).status());
  const auto timeout = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::duration<double>(exposure_s + config_.frame_timeout_margin_s));
  return withRetries(r, step, [&] { return devices_.ccd->snap(timeout, r.control.token()); });
}

Status Sequencer::prepareOptics(Run& r) {
  for (drivers::LightSource* l : {devices_.lamp, devices_.ol490}) {
    if (!l || (l->state() != DeviceState::Ready && l->state() != DeviceState::Busy)) continue;
    auto on = l->outputOn();
    if (on.ok()) r.lights_before.emplace_back(l, *on);
  }
  const auto timeout = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::duration<double>(config_.settle_timeout_s));
  // The LCTF slides into the camera's path for lctf mode and out of it for ol490 mode, where the rig can do
  // that itself (property in_path); otherwise it is the operator's job (docs/daemon.md).
  if (devices_.lctf && devices_.lctf->state() == DeviceState::Ready &&
      devices_.lctf->properties().find("in_path") && !devices_.lctf->properties().find("in_path")->read_only)
    MVHSI_RETURN_IF_ERROR(devices_.lctf->properties().set("in_path", r.plan.mode == SpectralMode::Lctf));
  if (r.plan.mode == SpectralMode::Lctf) {
    if (devices_.ol490 && devices_.ol490->state() == DeviceState::Ready)
      MVHSI_RETURN_IF_ERROR(devices_.ol490->setOutput(false));
    MVHSI_RETURN_IF_ERROR(devices_.lamp->setOutput(true));
    MVHSI_RETURN_IF_ERROR(devices_.lamp->waitSettled(timeout, r.control.token()));
    if (devices_.ol490 && devices_.ol490->state() == DeviceState::Ready)
      MVHSI_RETURN_IF_ERROR(devices_.ol490->waitSettled(timeout, r.control.token()));
  } else {
    if (devices_.lamp && devices_.lamp->state() == DeviceState::Ready) {
      MVHSI_RETURN_IF_ERROR(devices_.lamp->setOutput(false));
      MVHSI_RETURN_IF_ERROR(devices_.lamp->waitSettled(timeout, r.control.token()));
    }
    // White light over the whole range for the DSLR shot; bands follow per step.
    const drivers::LightSourceRange range = devices_.ol490->range();
    drivers::Spectrum flat;
    flat.start_nm = range.min_nm;
    flat.step_nm = (range.max_nm - range.min_nm) / 100.0;
    flat.values.assign(101, 1.0);
    MVHSI_RETURN_IF_ERROR(devices_.ol490->setSpectrum(flat));
    MVHSI_RETURN_IF_ERROR(devices_.ol490->setOutput(true));
    MVHSI_RETURN_IF_ERROR(devices_.ol490->waitSettled(timeout, r.control.token()));
  }
  return OkStatus();
}

Status Sequencer::lightsOff(Run& r) {
  if (r.lights_off) return OkStatus();
  const auto timeout = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::duration<double>(config_.settle_timeout_s));
  for (drivers::LightSource* l : {devices_.lamp, devices_.ol490}) {
    if (!l || l->state() != DeviceState::Ready) continue;
    MVHSI_RETURN_IF_ERROR(l->setOutput(false));
  }
  for (drivers::LightSource* l : {devices_.lamp, devices_.ol490}) {
    if (!l || l->state() != DeviceState::Ready) continue;
    MVHSI_RETURN_IF_ERROR(l->waitSettled(timeout, r.control.token()));
  }
  r.lights_off = true;
  return OkStatus();
}

void Sequencer::restore(Run& r) noexcept {
  if (r.target != Target::Scene && devices_.place_target) {
    Status st = devices_.place_target(Target::Scene);
    if (!st.ok()) log_->warn("capture {}: restoring the scene: {}", r.plan.id, messageOf(st));
  }
  for (auto [light, on] : r.lights_before) {
    if (light->state() != DeviceState::Ready) continue;
    auto now = light->outputOn();
    if (now.ok() && *now == on) continue;
    Status st = light->setOutput(on);
    if (!st.ok()) log_->warn("capture {}: restoring {}: {}", r.plan.id, light->info().id, messageOf(st));
  }
}

Status Sequencer::runStep(Run& r, const CaptureStep& step) {
  const std::string& id = r.plan.id;
  nlohmann::json meta = {{"capture_id", id}, {"role", toString(step.kind)}};
  if (step.kind != StepKind::Dslr) {
    meta["band"] = step.band;
    meta["wavelength_nm"] = step.wavelength_nm;
    meta["exposure_s"] = step.exposure_s;
  }
  TiffInfo info;
  info.software = fmt::format("mvhsid {} ({})", kVersion, gitRevision());

  if (step.kind == StepKind::Dslr) {
    drivers::StillSettings s = devices_.dslr->settings();
    s.raw = r.plan.dslr_raw;
    MVHSI_RETURN_IF_ERROR(devices_.dslr->configure(s).status());
    MVHSI_ASSIGN_OR_RETURN(drivers::StillImage img,
                           withRetries(r, step, [&] { return devices_.dslr->capture(r.control.token()); }));
    if (frame_observer_) frame_observer_(id, step, img.rgb);
    meta["iso"] = img.settings.iso;
    meta["shutter_s"] = img.settings.shutter_s;
    meta["aperture_f"] = img.settings.aperture_f;
    meta["captured_at"] = formatUtc(img.captured_at);
    info.description = meta.dump();
    info.datetime = tiffDateTime(img.captured_at);
    MVHSI_ASSIGN_OR_RETURN(FileEntry f, store_.writeTiff(id, step.file, img.rgb, "dslr", info));
    DslrEntry d;
    d.file = step.file;
    d.iso = img.settings.iso;
    d.shutter_s = img.settings.shutter_s;
    d.aperture_f = img.settings.aperture_f;
    d.bit_depth = img.bit_depth;
    d.width = img.rgb.cols;
    d.height = img.rgb.rows;
    d.captured_at = formatUtc(img.captured_at);
    r.manifest.files.push_back(f);
    if (img.raw) {
      const std::string raw_file = "dslr/multiview_raw.tiff";
      info.significant_bits = 12;
      MVHSI_ASSIGN_OR_RETURN(FileEntry fr, store_.writeTiff(id, raw_file, *img.raw, "dslr_raw", info));
      d.raw_file = raw_file;
      d.bayer_pattern = img.bayer_pattern;
      r.manifest.files.push_back(fr);
    }
    r.manifest.dslr = d;
    return OkStatus();
  }

  if (step.kind == StepKind::Dark) {
    MVHSI_RETURN_IF_ERROR(lightsOff(r));
  } else {
    const Target want = step.kind == StepKind::White ? Target::WhiteReference : Target::Scene;
    if (want != r.target) {
      if (devices_.place_target) MVHSI_RETURN_IF_ERROR(devices_.place_target(want));
      r.target = want;
    }
    MVHSI_RETURN_IF_ERROR(tune(r, step.wavelength_nm));
  }
  MVHSI_ASSIGN_OR_RETURN(drivers::Frame frame, exposeCcd(r, step, step.exposure_s));
  if (frame_observer_) frame_observer_(id, step, frame.pixels);
  meta["captured_at"] = formatUtc(frame.timestamp);
  meta["bit_depth"] = frame.bit_depth;
  meta["frame_index"] = frame.index;
  info.description = meta.dump();
  info.datetime = tiffDateTime(frame.timestamp);
  info.significant_bits = frame.bit_depth;
  const char* role = step.kind == StepKind::Band ? "band" : step.kind == StepKind::White ? "white" : "dark";
  MVHSI_ASSIGN_OR_RETURN(FileEntry f, store_.writeTiff(id, step.file, frame.pixels, role, info));
  r.manifest.files.push_back(f);
  BandEntry& b = r.manifest.bands[size_t(step.band)];
  const drivers::FrameSettings s = devices_.ccd->settings();
  if (step.kind == StepKind::Band) {
    b.file = step.file;
    b.exposure_s = frame.exposure_s;
    b.gain = s.gain;
    b.binning = s.binning;
    b.bit_depth = frame.bit_depth;
    b.captured_at = formatUtc(frame.timestamp);
    b.sensor_temperature_c = frame.sensor_temperature_c;
  } else if (step.kind == StepKind::White) {
    b.white = step.file;
    b.white_exposure_s = frame.exposure_s;
    b.white_gain = s.gain;
    if (b.file.empty()) {  // reference capture: record the camera settings with the white frame
      b.gain = s.gain;
      b.binning = s.binning;
      b.bit_depth = frame.bit_depth;
      b.captured_at = formatUtc(frame.timestamp);
      b.sensor_temperature_c = frame.sensor_temperature_c;
    }
  } else {
    b.dark = step.file;
    b.dark_exposure_s = frame.exposure_s;
    b.dark_gain = s.gain;
  }
  return OkStatus();
}

CaptureResult Sequencer::run(const CapturePlan& plan, CaptureControl& control,
                             const ProgressCallback& progress) {
  Run r{plan, control, progress};
  Manifest& m = r.manifest;
  m.capture_id = plan.id;
  m.kind = plan.kind;
  m.mode = std::string(toString(plan.mode));
  m.subject_id = plan.request.subject_id;
  m.session_id = plan.request.session_id;
  m.notes = plan.request.notes;
  m.software.version = kVersion;
  m.software.git = gitRevision();
  m.rig.name = devices_.rig_name;
  m.rig.config_sha256 = devices_.config_sha256;
  if (devices_.scene) m.scene = devices_.scene();
  m.started_at = formatUtc(clock_.wallNow());
  m.references_from = plan.request.references_from;
  m.steps_total = int(plan.steps.size());
  const std::vector<std::pair<std::string, drivers::Device*>> used = {
      {"dslr", plan.kind == "subject" ? devices_.dslr : nullptr},
      {"ccd", devices_.ccd},
      {"lctf", plan.mode == SpectralMode::Lctf ? devices_.lctf : nullptr},
      {"lamp", plan.mode == SpectralMode::Lctf ? devices_.lamp : nullptr},
      {"ol490", plan.mode == SpectralMode::Ol490 ? devices_.ol490 : nullptr}};
  for (const auto& [role, d] : used) {
    if (!d) continue;
    const drivers::DeviceInfo& i = d->info();
    m.devices[role] = DeviceRecord{i.backend, i.model, i.serial, i.firmware, propertiesJson(*d)};
  }
  for (size_t i = 0; i < plan.wavelengths_nm.size(); ++i) {
    BandEntry b;
    b.index = int(i);
    b.wavelength_nm = plan.wavelengths_nm[i];
    b.fwhm_nm = plan.fwhm_nm;
    b.exposure_s = plan.exposures_s[i];
    if (plan.reference) {
      for (const BandEntry& rb : plan.reference->bands) {
        if (std::abs(rb.wavelength_nm - b.wavelength_nm) >= 0.01) continue;
        // The reference's frames keep their own settings: the camera gain may have changed since. An older
        // reference manifest has no white_gain/dark_gain; its band `gain` is the one its white was taken
        // with.
        b.white = rb.white;
        b.white_exposure_s = rb.white_exposure_s;
        b.white_gain = rb.white_gain > 0 ? rb.white_gain : rb.gain;
        b.dark = rb.dark;
        b.dark_exposure_s = rb.dark_exposure_s;
        b.dark_gain = rb.dark_gain > 0 ? rb.dark_gain : rb.gain;
      }
    }
    m.bands.push_back(b);
  }

  CaptureResult result;
  result.id = plan.id;
  auto emit = [&](ProgressEvent ev) {
    ev.capture_id = plan.id;
    ev.total_steps = int(plan.steps.size());
    ev.time = clock_.wallNow();
    progress(ev);
  };
  auto finish = [&](const std::string& state, const std::string& error) {
    m.state = state;
    m.error = error;
    m.finished_at = formatUtc(clock_.wallNow());
    Status st = store_.writeManifest(m);
    if (!st.ok()) {
      // The previous manifest (state in_progress) stays; start-up reconciliation will finish the record.
      log_->error("capture {}: {}", plan.id, messageOf(st));
      if (m.error.empty()) m.error = messageOf(st);
    }
    if (catalogue_) {
      Status c = catalogue_->upsert(CatalogueEntry::fromManifest(m));
      if (!c.ok()) log_->warn("capture {}: {}", plan.id, messageOf(c));
    }
    result.state = m.state;
    result.error = m.error;
    result.manifest = m;
    ProgressEvent ev;
    ev.type = ProgressEvent::Type::Finished;
    ev.step = m.steps_done;
    ev.state = m.state;
    ev.error = m.error;
    ev.message = state == state::kComplete ? "capture complete" : "capture " + state + ": " + error;
    emit(ev);
    if (state == state::kComplete)
      log_->info("capture {}: complete ({} files)", plan.id, m.files.size());
    else
      log_->warn("capture {}: {}: {}", plan.id, state, error);
    return result;
  };

  // createCapture fsyncs captures/ (the directory is durable); the first manifest need not be: lost by a
  // power loss, reconciliation finds a directory without manifest and records it as incomplete.
  Status st = store_.createCapture(plan.id);
  if (st.ok()) st = store_.writeManifest(m, /*durable=*/false);
  if (!st.ok()) {
    result.state = state::kFailed;
    result.error = messageOf(st);
    result.manifest = m;
    ProgressEvent ev;
    ev.type = ProgressEvent::Type::Finished;
    ev.state = result.state;
    ev.error = result.error;
    ev.message = "capture failed: " + result.error;
    emit(ev);
    log_->error("capture {}: {}", plan.id, result.error);
    return result;
  }
  if (catalogue_) {
    Status c = catalogue_->upsert(CatalogueEntry::fromManifest(m));
    if (!c.ok()) log_->warn("capture {}: {}", plan.id, messageOf(c));
  }
  log_->info("capture {}: started ({} mode, {} steps, kind {})", plan.id, toString(plan.mode),
             plan.steps.size(), plan.kind);
  {
    ProgressEvent ev;
    ev.type = ProgressEvent::Type::Started;
    ev.message =
        fmt::format("{} capture in {} mode: {} steps", plan.kind, toString(plan.mode), plan.steps.size());
    emit(ev);
  }

  auto stopped = [&](const Status& cause) {
    const std::string reason = control.reason().empty() ? "aborted" : control.reason();
    restore(r);
    return finish(
        state::kAborted,
        cause.ok() ? reason : fmt::format("{} (during step {}: {})", reason, r.step_index, messageOf(cause)));
  };
  st = prepareOptics(r);
  if (!st.ok()) {
    if (control.stopRequested()) return stopped(OkStatus());
    restore(r);
    return finish(state::kFailed, "preparing the optics: " + messageOf(st));
  }
  for (size_t i = 0; i < plan.steps.size(); ++i) {
    const CaptureStep& step = plan.steps[i];
    r.step_index = int(i);
    if (control.stopRequested()) return stopped(OkStatus());
    ProgressEvent ev;
    ev.type = ProgressEvent::Type::StepStarted;
    ev.step = int(i);
    ev.step_kind = step.kind;
    ev.wavelength_nm = step.wavelength_nm;
    ev.exposure_s = step.exposure_s;
    ev.message = step.kind == StepKind::Dslr ? std::string("multiview shot")
                                             : fmt::format("{} {} nm, {:.3f} s", toString(step.kind),
                                                           nmLabel(step.wavelength_nm), step.exposure_s);
    emit(ev);
    st = runStep(r, step);
    if (!st.ok()) {
      if (control.token().stop_requested() || st.code() == Code::kAborted) return stopped(OkStatus());
      restore(r);
      return finish(state::kFailed,
                    fmt::format("step {} ({}{}): {}", i, toString(step.kind),
                                step.kind == StepKind::Dslr ? "" : " " + nmLabel(step.wavelength_nm) + " nm",
                                messageOf(st)));
    }
    m.steps_done = int(i) + 1;
    // After the last step the final (durable) manifest follows at once; before it, a per-step rewrite.
    st = i + 1 < plan.steps.size() ? store_.writeManifest(m, /*durable=*/false) : OkStatus();
    if (!st.ok()) {
      restore(r);
      return finish(state::kFailed, messageOf(st));
    }
    ev.type = ProgressEvent::Type::StepFinished;
    ev.file = m.files.back();
    ev.message = fmt::format("wrote {}", step.file);
    emit(ev);
  }
  restore(r);
  return finish(state::kComplete, "");
}

}  // namespace mvhsi::daemon
