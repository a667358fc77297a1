// SPDX-License-Identifier: Apache-2.0
// Sequencer::plan: a request checked against the rig, the config and the disk, turned into the steps to run.
#include <algorithm>
#include <cmath>

#include "daemon/sequencer/sequencer.h"
#include "daemon/sequencer/step_files.h"

namespace mvhsi::daemon {

using Code = absl::StatusCode;

namespace {

// Whether the capture takes its own white / dark frames.
struct References {
  bool white = false, dark = false;
};

StatusOr<References> planKind(const CaptureRequest& req, CapturePlan& p) {
  p.kind = req.kind;
  References refs{req.white, req.dark};
  if (p.kind == CaptureKind::Reference) {
    if (!refs.white && !refs.dark) refs.white = refs.dark = true;  // white + dark unless told otherwise
    if (!req.references_from.empty())
      return absl::InvalidArgumentError("a reference capture cannot itself use --references");
  }
  if (!req.references_from.empty() && (refs.white || refs.dark))
    return absl::InvalidArgumentError(
        "choose either white/dark frames in this capture or --references to an earlier reference capture, "
        "not both");
  return refs;
}

// One value per band: none given = `fallback` for all, one = that for all, else one per band; each within
// the configured exposure limits.
StatusOr<std::vector<double>> perBand(const std::vector<double>& given, double fallback, const char* what,
                                      const std::vector<double>& wavelengths_nm,
                                      const SequencerConfig& config) {
  const size_t n = wavelengths_nm.size();
  std::vector<double> out;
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
    if (!(out[i] >= config.exposure_min_s && out[i] <= config.exposure_max_s))
      return absl::OutOfRangeError(fmt::format(
          "{} {} s for {} nm is outside the allowed {}–{} s (sequencer.exposure_min_s / exposure_max_s)",
          what, out[i], wavelengths_nm[i], config.exposure_min_s, config.exposure_max_s));
  return out;
}

// An earlier reference capture: a reference capture, complete, same mode, a white frame at every wavelength.
Status checkReference(const Manifest& ref, const std::string& id, const CapturePlan& p) {
  if (ref.kind != CaptureKind::Reference)
    return absl::FailedPreconditionError(
        fmt::format("capture {} is a {} capture, not a reference capture (mvhsictl list --kind reference)",
                    id, toString(ref.kind)));
  if (ref.state != CaptureState::Complete)
    return absl::FailedPreconditionError(
        fmt::format("reference capture {} is {}, not complete; take a new one", id, toString(ref.state)));
  if (ref.mode != p.mode)
    return absl::FailedPreconditionError(
        fmt::format("reference capture {} was taken in {} mode, this capture is {}", id, toString(ref.mode),
                    toString(p.mode)));
  for (double nm : p.wavelengths_nm) {
    bool found = false;
    for (const BandEntry& b : ref.bands)
      found = found || (std::abs(b.wavelength_nm - nm) < 0.01 && !b.white.empty());
    if (!found) {
      std::string have;
      for (const BandEntry& b : ref.bands) have += (have.empty() ? "" : ", ") + nmLabel(b.wavelength_nm);
      return absl::FailedPreconditionError(
          fmt::format("reference capture {} has no white frame at {} nm (it has {}); take a reference with "
                      "these wavelengths",
                      id, nmLabel(nm), have));
    }
  }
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

std::vector<CaptureStep> planSteps(const CapturePlan& p, const References& refs) {
  std::vector<CaptureStep> steps;
  const size_t n = p.wavelengths_nm.size();
  auto add = [&](StepKind kind, const std::vector<double>& exposures) {
    for (size_t i = 0; i < n; ++i)
      steps.push_back(
          {kind, int(i), p.wavelengths_nm[i], exposures[i], stepFile(kind, int(i), p.wavelengths_nm[i])});
  };
  if (p.kind == CaptureKind::Subject) {
    if (p.request.multiview) steps.push_back({StepKind::Dslr, -1, 0, 0, stepFile(StepKind::Dslr, -1, 0)});
    add(StepKind::Band, p.exposures_s);
  }
  if (refs.white) add(StepKind::White, p.white_exposures_s);
  if (refs.dark) add(StepKind::Dark, p.exposures_s);
  return steps;
}

}  // namespace

StatusOr<CapturePlan> Sequencer::plan(const CaptureRequest& req) {
  CapturePlan p;
  p.request = req;
  MVHSI_ASSIGN_OR_RETURN(const References refs, planKind(req, p));
  p.mode = req.mode.value_or(config_.mode);
  MVHSI_RETURN_IF_ERROR(planDevices(p, refs.white));
  MVHSI_RETURN_IF_ERROR(planBands(req, p));
  if (!req.references_from.empty()) {
    // It becomes a path: a capture id or nothing, whoever calls plan().
    if (!isValidCaptureId(req.references_from))
      return absl::InvalidArgumentError("references_from is not a capture id (YYYYMMDDTHHMMSSZ-xxxxxx)");
    auto ref = store_.readManifest(req.references_from);
    if (!ref.ok() && ref.status().code() == Code::kNotFound)
      return absl::NotFoundError(fmt::format(
          "reference capture {} not found (mvhsictl list --kind reference)", req.references_from));
    if (!ref.ok()) return ref.status();
    MVHSI_RETURN_IF_ERROR(checkReference(*ref, req.references_from, p));
    p.reference = *ref;
  }
  p.steps = planSteps(p, refs);
  MVHSI_RETURN_IF_ERROR(openDevices(p));
  p.estimated_bytes = estimateBytes(p);
  MVHSI_RETURN_IF_ERROR(store_.checkFreeSpace(p.estimated_bytes, reserve_bytes_));
  const std::vector<std::string> ids = store_.listCaptures();
  p.id = nextCaptureId(clock_.wallNow(), ids.empty() ? std::string() : ids.back());
  return p;
}

Status Sequencer::planDevices(CapturePlan& p, bool white) const {
  if (!devices_.ccd)
    return absl::FailedPreconditionError(
        "the rig config has no 'ccd' device: a capture needs the spectral camera");
  if (p.kind == CaptureKind::Subject && p.request.multiview && !devices_.dslr)
    return absl::FailedPreconditionError(
        "the rig config has no 'dslr' device: a subject capture starts with the multiview shot");
  if (p.mode == SpectralMode::Lctf) {
    if (!devices_.lctf)
      return absl::FailedPreconditionError(
          "lctf mode needs a tunable filter: the rig config has no 'lctf' device (or use --mode ol490)");
    if (!devices_.lamp)
      return absl::FailedPreconditionError(
          "lctf mode needs a broadband lamp: the rig config has no 'lamp' device (or use --mode ol490)");
    p.fwhm_nm = devices_.lctf->range().fwhm_nm;
  } else {
    if (!devices_.ol490)
      return absl::FailedPreconditionError(
          "ol490 mode needs a tunable light source: the rig config has no 'ol490' device (or use --mode "
          "lctf)");
    if (!devices_.ol490->range().tunable)
      return absl::FailedPreconditionError("ol490 mode: the 'ol490' device is not tunable");
    p.fwhm_nm = std::max(config_.ol490_bandwidth_nm, devices_.ol490->range().resolution_nm);
  }
  if (!config_.trigger_line.empty()) {
    if (!devices_.trigger)
      return absl::FailedPreconditionError(fmt::format(
          "sequencer.trigger_line is '{}' but the rig config has no 'trigger' device", config_.trigger_line));
    const auto lines = devices_.trigger->lines();
    if (std::none_of(lines.begin(), lines.end(), [&](const drivers::TriggerLine& l) {
          return l.name == config_.trigger_line && l.direction == drivers::LineDirection::Output;
        }))
      return absl::FailedPreconditionError(fmt::format(
          "sequencer.trigger_line '{}' is not an output line of the trigger device", config_.trigger_line));
  }
  if (white && p.kind == CaptureKind::Subject && !devices_.white_target && !devices_.ask_operator)
    return absl::FailedPreconditionError(
        "this rig cannot put the white tile under the tube by itself: take the white/dark frames as a "
        "separate "
        "reference capture with the tile in place, then capture with --references <that id>");
  return OkStatus();
}

Status Sequencer::planBands(const CaptureRequest& req, CapturePlan& p) const {
  const bool lctf = p.mode == SpectralMode::Lctf;
  const double lo = lctf ? devices_.lctf->range().min_nm : devices_.ol490->range().min_nm;
  const double hi = lctf ? devices_.lctf->range().max_nm : devices_.ol490->range().max_nm;
  p.wavelengths_nm = req.wavelengths_nm.empty() ? config_.wavelengths_nm : req.wavelengths_nm;
  const size_t n = p.wavelengths_nm.size();
  if (n == 0 || int(n) > config_.max_wavelengths)
    return absl::InvalidArgumentError(
        fmt::format("need 1 to {} wavelengths, got {}", config_.max_wavelengths, n));
  const char* device = lctf ? "LCTF's" : "OL490's";
  for (double nm : p.wavelengths_nm)
    if (!std::isfinite(nm) || nm < lo || nm > hi)
      return absl::OutOfRangeError(
          fmt::format("wavelength {} nm is outside the {} range [{}, {}] nm", nm, device, lo, hi));
  // What the device resolves: the LCTF's fixed passband width, the OL490's narrowest band.
  const double resolution_nm = lctf ? devices_.lctf->range().fwhm_nm : devices_.ol490->range().resolution_nm;
  MVHSI_RETURN_IF_ERROR(checkBandSpacing(p.wavelengths_nm, resolution_nm, device));
  MVHSI_ASSIGN_OR_RETURN(p.exposures_s,
                         perBand(req.exposures_s, config_.exposure_s, "exposure", p.wavelengths_nm, config_));
  if (req.white_exposures_s.empty()) {
    p.white_exposures_s.clear();
    for (double e : p.exposures_s)
      p.white_exposures_s.push_back(std::max(config_.exposure_min_s, e * config_.white_exposure_scale));
  } else {
    MVHSI_ASSIGN_OR_RETURN(p.white_exposures_s,
                           perBand(req.white_exposures_s, 0, "white exposure", p.wavelengths_nm, config_));
  }
  p.dslr_raw = req.dslr_raw.value_or(config_.dslr_raw);
  return OkStatus();
}

std::vector<drivers::Device*> Sequencer::usedDevices(const CapturePlan& p) const {
  std::vector<drivers::Device*> used = {devices_.ccd};
  if (p.kind == CaptureKind::Subject && p.request.multiview) used.push_back(devices_.dslr);
  if (p.mode == SpectralMode::Lctf) {
    used.push_back(devices_.lctf);
    used.push_back(devices_.lamp);
  } else {
    used.push_back(devices_.ol490);
  }
  if (!config_.trigger_line.empty()) used.push_back(devices_.trigger);
  return used;
}

// Reconnects a device that was closed, disconnected or in error (a replugged camera works again).
Status Sequencer::reopen(drivers::Device* d) const {
  if (d->state() == drivers::DeviceState::Ready || d->state() == drivers::DeviceState::Busy)
    return OkStatus();
  Status st = devices_.reopen ? devices_.reopen(*d) : d->open();
  if (!st.ok())
    return Status(Code::kUnavailable,
                  fmt::format("{} is {} and could not be reopened ({}); check its cable and power",
                              d->info().id, drivers::toString(d->state()), messageOf(st)));
  return OkStatus();
}

// The devices the plan uses must answer; a replugged one is reopened.
Status Sequencer::openDevices(const CapturePlan& p) const {
  for (drivers::Device* d : usedDevices(p)) MVHSI_RETURN_IF_ERROR(reopen(d));
  return OkStatus();
}

// Every frame at full size plus TIFF/manifest overhead.
uint64_t Sequencer::estimateBytes(const CapturePlan& p) const {
  const drivers::FrameSettings s = devices_.ccd->settings();
  const cv::Size roi = s.roi.empty() ? devices_.ccd->sensorSize() : s.roi.size();
  const uint64_t frame_bytes = uint64_t(roi.width / s.binning) * uint64_t(roi.height / s.binning) * 2;
  uint64_t bytes = 0;
  for (const CaptureStep& step : p.steps) {
    if (step.kind == StepKind::Dslr) {
      const cv::Size sz = devices_.dslr->imageSize();
      const uint64_t px = uint64_t(sz.width) * uint64_t(sz.height);
      bytes += px * 3 * 2;  // 16-bit worst case
      if (p.dslr_raw) bytes += px * 2;
    } else {
      bytes += frame_bytes;
    }
    bytes += 64 * 1024;
  }
  return bytes;
}

}  // namespace mvhsi::daemon
