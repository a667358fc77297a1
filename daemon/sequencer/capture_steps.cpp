// SPDX-License-Identifier: Apache-2.0
// The steps of a capture (paper §2.3): the optics prepared, the DSLR shot, each band tuned and exposed, the
// white and dark references; every frame written and entered in the manifest.
#include <nlohmann/json.hpp>

#include "daemon/sequencer/capture_run.h"
#include "daemon/sequencer/sequencer.h"
#include "mvhsi/version.h"

namespace mvhsi::daemon {

using drivers::DeviceState;
using drivers::Target;
using Code = absl::StatusCode;

namespace {

std::chrono::nanoseconds seconds(double s) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s));
}

std::string tiffDateTime(Clock::WallTime t) {
  const std::string iso = formatUtc(t);  // 2026-12-14T17:11:20.123Z → 2026:12:14 17:11:20
  std::string d = iso.substr(0, 19);
  d[4] = ':';
  d[7] = ':';
  d[10] = ' ';
  return d;
}

// What every frame's TIFF description says about its step.
nlohmann::json stepMeta(const std::string& capture_id, const CaptureStep& step) {
  nlohmann::json meta = {{"capture_id", capture_id}, {"role", toString(step.kind)}};
  if (step.kind != StepKind::Dslr) {
    meta["band"] = step.band;
    meta["wavelength_nm"] = step.wavelength_nm;
    meta["exposure_s"] = step.exposure_s;
  }
  return meta;
}

io::TiffTags softwareInfo() {
  io::TiffTags info;
  info.software = fmt::format("mvhsid {} ({})", kVersion, gitRevision());
  return info;
}

}  // namespace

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
    ev.step = r.step_index;
    ev.step_kind = step.kind;
    ev.wavelength_nm = step.wavelength_nm;
    ev.exposure_s = step.exposure_s;
    ev.message = fmt::format("retrying after: {}", why);
    emit(r, ev);
  }
}

Status Sequencer::tune(Run& r, double nm) {
  const auto timeout = seconds(config_.settle_timeout_s);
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
  const auto timeout = seconds(exposure_s + config_.frame_timeout_margin_s);
  return withRetries(r, step, [&] { return devices_.ccd->snap(timeout, r.control.token()); });
}

Status Sequencer::prepareOptics(Run& r) {
  for (drivers::LightSource* l : {devices_.lamp, devices_.ol490}) {
    if (!l || (l->state() != DeviceState::Ready && l->state() != DeviceState::Busy)) continue;
    auto on = l->outputOn();
    if (on.ok()) r.lights_before.emplace_back(l, *on);
  }
  const auto timeout = seconds(config_.settle_timeout_s);
  // The LCTF slides into the camera's path for lctf mode and out of it for ol490 mode where the rig can do
  // that itself; otherwise it is the operator's job (docs/daemon.md).
  if (devices_.lctf && devices_.lctf->state() == DeviceState::Ready && devices_.lctf->hasSlide())
    MVHSI_RETURN_IF_ERROR(devices_.lctf->setInPath(r.plan.mode == SpectralMode::Lctf));
  if (r.plan.mode == SpectralMode::Lctf) {
    if (devices_.ol490 && devices_.ol490->state() == DeviceState::Ready)
      MVHSI_RETURN_IF_ERROR(devices_.ol490->setOutput(false));
    MVHSI_RETURN_IF_ERROR(devices_.lamp->setOutput(true));
    MVHSI_RETURN_IF_ERROR(devices_.lamp->waitSettled(timeout, r.control.token()));
    if (devices_.ol490 && devices_.ol490->state() == DeviceState::Ready)
      MVHSI_RETURN_IF_ERROR(devices_.ol490->waitSettled(timeout, r.control.token()));
    return OkStatus();
  }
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
  return devices_.ol490->waitSettled(timeout, r.control.token());
}

Status Sequencer::lightsOff(Run& r) {
  if (r.lights_off) return OkStatus();
  const auto timeout = seconds(config_.settle_timeout_s);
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

Status Sequencer::runStep(Run& r, const CaptureStep& step) {
  return step.kind == StepKind::Dslr ? runDslrStep(r, step) : runCcdStep(r, step);
}

Status Sequencer::runDslrStep(Run& r, const CaptureStep& step) {
  const std::string& id = r.plan.id;
  drivers::StillSettings s = devices_.dslr->settings();
  s.raw = r.plan.dslr_raw;
  MVHSI_RETURN_IF_ERROR(devices_.dslr->configure(s).status());
  MVHSI_ASSIGN_OR_RETURN(drivers::StillImage img,
                         withRetries(r, step, [&] { return devices_.dslr->capture(r.control.token()); }));
  if (frame_observer_) frame_observer_(id, step, img.rgb);
  nlohmann::json meta = stepMeta(id, step);
  meta["iso"] = img.settings.iso;
  meta["shutter_s"] = img.settings.shutter_s;
  meta["aperture_f"] = img.settings.aperture_f;
  meta["captured_at"] = formatUtc(img.captured_at);
  io::TiffTags info = softwareInfo();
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

Status Sequencer::runCcdStep(Run& r, const CaptureStep& step) {
  const std::string& id = r.plan.id;
  if (step.kind == StepKind::Dark) {
    MVHSI_RETURN_IF_ERROR(lightsOff(r));
  } else {
    const Target want = step.kind == StepKind::White ? Target::WhiteReference : Target::Scene;
    if (want != r.target) {
      if (devices_.white_target) MVHSI_RETURN_IF_ERROR(devices_.white_target->place(want, r.control.token()));
      r.target = want;
    }
    MVHSI_RETURN_IF_ERROR(tune(r, step.wavelength_nm));
  }
  MVHSI_ASSIGN_OR_RETURN(drivers::Frame frame, exposeCcd(r, step, step.exposure_s));
  if (frame_observer_) frame_observer_(id, step, frame.pixels);
  nlohmann::json meta = stepMeta(id, step);
  meta["captured_at"] = formatUtc(frame.timestamp);
  meta["bit_depth"] = frame.bit_depth;
  meta["frame_index"] = frame.index;
  io::TiffTags info = softwareInfo();
  info.description = meta.dump();
  info.datetime = tiffDateTime(frame.timestamp);
  info.significant_bits = frame.bit_depth;
  MVHSI_ASSIGN_OR_RETURN(
      FileEntry f, store_.writeTiff(id, step.file, frame.pixels, std::string(toString(step.kind)), info));
  r.manifest.files.push_back(f);
  recordFrame(r, step, frame);
  return OkStatus();
}

// The frame's entry in its band of the manifest: the band itself, its white or its dark.
void Sequencer::recordFrame(Run& r, const CaptureStep& step, const drivers::Frame& frame) {
  BandEntry& b = r.manifest.bands[size_t(step.band)];
  const drivers::FrameSettings s = devices_.ccd->settings();
  const bool reference_capture = b.file.empty();  // a white without a band: record the camera with it
  if (step.kind == StepKind::Band || (step.kind == StepKind::White && reference_capture)) {
    b.gain = s.gain;
    b.binning = s.binning;
    b.bit_depth = frame.bit_depth;
    b.captured_at = formatUtc(frame.timestamp);
    b.sensor_temperature_c = frame.sensor_temperature_c;
  }
  if (step.kind == StepKind::Band) {
    b.file = step.file;
    b.exposure_s = frame.exposure_s;
  } else if (step.kind == StepKind::White) {
    b.white = step.file;
    b.white_exposure_s = frame.exposure_s;
    b.white_gain = s.gain;
  } else {
    b.dark = step.file;
    b.dark_exposure_s = frame.exposure_s;
    b.dark_gain = s.gain;
  }
}

}  // namespace mvhsi::daemon
