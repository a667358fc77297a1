// SPDX-License-Identifier: Apache-2.0
// The light path of a capture: lights and filter slide for the mode, each band commanded (ahead of time,
// while the camera reads out the previous frame) and settled, lights off for the darks, and the devices
// reopened after one vanished.
#include "daemon/sequencer/capture_run.h"
#include "daemon/sequencer/sequencer.h"

namespace mvhsi::daemon {

using drivers::DeviceState;
using drivers::Target;

std::chrono::nanoseconds Sequencer::settleTimeout() const {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::duration<double>(config_.settle_timeout_s));
}

// A light's own switching time (a lamp's warm-up, a manual lamp's operator) on top of the settle margin.
std::chrono::nanoseconds Sequencer::lightTimeout(const drivers::LightSource& light) const {
  return settleTimeout() + light.switchingTime();
}

// Starts moving the light path to `nm` (the filter's wavelength, or the OL490's band with its shutter open)
// and returns: tune() waits for it to settle.
Status Sequencer::command(Run& r, double nm) {
  r.commanded_nm.reset();
  if (r.plan.mode == SpectralMode::Lctf) {
    MVHSI_RETURN_IF_ERROR(devices_.lctf->setWavelength(nm));
  } else {
    MVHSI_RETURN_IF_ERROR(devices_.ol490->setBand(nm, r.plan.fwhm_nm));
    MVHSI_ASSIGN_OR_RETURN(bool on, devices_.ol490->outputOn());
    if (!on) MVHSI_RETURN_IF_ERROR(devices_.ol490->setOutput(true));
  }
  r.commanded_nm = nm;
  return OkStatus();
}

Status Sequencer::tune(Run& r, double nm) {
  if (r.commanded_nm != nm) MVHSI_RETURN_IF_ERROR(command(r, nm));
  if (r.plan.mode == SpectralMode::Lctf)
    return devices_.lctf->waitSettled(settleTimeout(), r.control.token());
  return devices_.ol490->waitSettled(settleTimeout(), r.control.token());
}

// Called once the running step's exposure is over (the CCD reads out, the DSLR transfers): the next step's
// band is commanded now so it settles meanwhile. Only when the next step keeps the target and the lights;
// a failure here is left to the next step's own tune(), which reports it.
void Sequencer::prepareNext(Run& r, size_t next) {
  if (next >= r.plan.steps.size()) return;
  const CaptureStep& step = r.plan.steps[next];
  if (step.kind != StepKind::Band && step.kind != StepKind::White) return;
  const Target want = step.kind == StepKind::White ? Target::WhiteReference : Target::Scene;
  if (want != r.target || r.lights_off || r.commanded_nm == step.wavelength_nm) return;
  Status st = command(r, step.wavelength_nm);
  if (!st.ok())
    log_->warn("capture {}: tuning ahead to {} nm: {}", r.plan.id, step.wavelength_nm, messageOf(st));
}

Status Sequencer::prepareOptics(Run& r) {
  for (drivers::LightSource* l : {devices_.lamp, devices_.ol490}) {
    if (!l || (l->state() != DeviceState::Ready && l->state() != DeviceState::Busy)) continue;
    auto on = l->outputOn();
    if (on.ok()) r.lights_before.emplace_back(l, *on);
  }
  // The LCTF slides into the camera's path for lctf mode and out of it for ol490 mode where the rig can do
  // that itself; otherwise it is the operator's job (docs/daemon.md).
  if (devices_.lctf && devices_.lctf->state() == DeviceState::Ready && devices_.lctf->hasSlide())
    MVHSI_RETURN_IF_ERROR(devices_.lctf->setInPath(r.plan.mode == SpectralMode::Lctf));
  return setUpLights(r);
}

// The lights of the mode: the lamp (lctf mode) or the OL490's white light for the DSLR shot (ol490 mode,
// bands follow per step), the other source off.
Status Sequencer::setUpLights(Run& r) {
  r.commanded_nm.reset();
  if (r.plan.mode == SpectralMode::Lctf) {
    if (devices_.ol490 && devices_.ol490->state() == DeviceState::Ready)
      MVHSI_RETURN_IF_ERROR(devices_.ol490->setOutput(false));
    MVHSI_RETURN_IF_ERROR(devices_.lamp->setOutput(true));
    MVHSI_RETURN_IF_ERROR(devices_.lamp->waitSettled(lightTimeout(*devices_.lamp), r.control.token()));
    if (devices_.ol490 && devices_.ol490->state() == DeviceState::Ready)
      MVHSI_RETURN_IF_ERROR(devices_.ol490->waitSettled(lightTimeout(*devices_.ol490), r.control.token()));
    return OkStatus();
  }
  if (devices_.lamp && devices_.lamp->state() == DeviceState::Ready) {
    MVHSI_RETURN_IF_ERROR(devices_.lamp->setOutput(false));
    MVHSI_RETURN_IF_ERROR(devices_.lamp->waitSettled(lightTimeout(*devices_.lamp), r.control.token()));
  }
  const drivers::LightSourceRange range = devices_.ol490->range();
  drivers::Spectrum flat;
  flat.start_nm = range.min_nm;
  flat.step_nm = (range.max_nm - range.min_nm) / 100.0;
  flat.values.assign(101, 1.0);
  MVHSI_RETURN_IF_ERROR(devices_.ol490->setSpectrum(flat));
  MVHSI_RETURN_IF_ERROR(devices_.ol490->setOutput(true));
  return devices_.ol490->waitSettled(lightTimeout(*devices_.ol490), r.control.token());
}

Status Sequencer::lightsOff(Run& r) {
  if (r.lights_off) return OkStatus();
  for (drivers::LightSource* l : {devices_.lamp, devices_.ol490}) {
    if (!l || l->state() != DeviceState::Ready) continue;
    MVHSI_RETURN_IF_ERROR(l->setOutput(false));
  }
  for (drivers::LightSource* l : {devices_.lamp, devices_.ol490}) {
    if (!l || l->state() != DeviceState::Ready) continue;
    MVHSI_RETURN_IF_ERROR(l->waitSettled(lightTimeout(*l), r.control.token()));
  }
  r.lights_off = true;
  r.commanded_nm.reset();
  return OkStatus();
}

// After a device vanished: every device of the plan open again, and the lights as the mode wants them (a
// reopened light starts off, a reopened filter anywhere). The step then runs again from its start.
Status Sequencer::recover(Run& r) {
  for (drivers::Device* d : usedDevices(r.plan)) MVHSI_RETURN_IF_ERROR(reopen(d));
  r.lights_off = false;
  return setUpLights(r);
}

// The white tile (or the scene) under the tube for `step`, the light path tuned to its band, or every light
// off for a dark.
Status Sequencer::prepareCcdStep(Run& r, const CaptureStep& step) {
  if (step.kind == StepKind::Dark) {
    MVHSI_RETURN_IF_ERROR(lightsOff(r));
    if (!devices_.dark_needs_cap || r.lens_capped) return OkStatus();
    MVHSI_RETURN_IF_ERROR(askOperator(r, step, {OperatorActionKind::CapLens},
                                      "cap the spectral camera's lens for the dark frames"));
    r.lens_capped = true;
    return OkStatus();
  }
  MVHSI_RETURN_IF_ERROR(uncapLens(r, step));
  const Target want = step.kind == StepKind::White ? Target::WhiteReference : Target::Scene;
  if (want != r.target) MVHSI_RETURN_IF_ERROR(placeTarget(r, step, want));
  return tune(r, step.wavelength_nm);
}

// A frame that must see light after the darks (of this capture or of the last one) has the cap taken off
// first: a capped lens would make every band a dark frame.
Status Sequencer::uncapLens(Run& r, const CaptureStep& step) {
  if (!r.lens_capped) return OkStatus();
  MVHSI_RETURN_IF_ERROR(
      askOperator(r, step, {OperatorActionKind::UncapLens}, "take the cap off the spectral camera's lens"));
  r.lens_capped = false;
  return OkStatus();
}

// The rig's white target puts the tile in place; without one the operator does, when asked.
Status Sequencer::placeTarget(Run& r, const CaptureStep& step, Target target) {
  if (devices_.white_target) {
    MVHSI_RETURN_IF_ERROR(devices_.white_target->place(target, r.control.token()));
  } else if (target == Target::WhiteReference) {
    MVHSI_RETURN_IF_ERROR(askOperator(r, step, {OperatorActionKind::PlaceWhiteTile},
                                      "place the white reference tile under the mirror tube"));
  } else {
    MVHSI_RETURN_IF_ERROR(
        askOperator(r, step, {OperatorActionKind::RemoveWhiteTile}, "take the white reference tile away"));
  }
  r.target = target;
  return OkStatus();
}

// Announced as an OperatorPrompt event (its id is what `mvhsictl ack` acknowledges), then waits. Without
// anyone to ask (a rig that was expected to do it itself) the capture cannot go on.
Status Sequencer::askOperator(Run& r, const CaptureStep& step, const OperatorAction& action,
                              const std::string& text) {
  if (!devices_.ask_operator)
    return absl::FailedPreconditionError(
        fmt::format("the rig cannot {} by itself and nobody can be asked", text));
  log_->info("capture {}: waiting for the operator to {}", r.plan.id, text);
  return devices_.ask_operator(
      r.plan.id, action, text,
      [&](uint64_t id) {
        ProgressEvent ev;
        ev.type = ProgressEvent::Type::OperatorPrompt;
        ev.step = r.step_index;
        ev.step_kind = step.kind;
        ev.wavelength_nm = step.wavelength_nm;
        ev.exposure_s = step.exposure_s;
        ev.prompt_id = id;
        ev.prompt_action = action;
        ev.message = fmt::format("{}, then acknowledge: mvhsictl ack {}", text, r.plan.id);
        emit(r, ev);
      },
      r.control.token());
}

// A DSLR shot again (a retry) after the OL490 was moved to a band ahead of time: white light first.
// The five views must see the subject: a tile the last capture left in place comes away first.
Status Sequencer::prepareDslrStep(Run& r, const CaptureStep& step) {
  if (r.target != Target::Scene) MVHSI_RETURN_IF_ERROR(placeTarget(r, step, Target::Scene));
  if (r.plan.mode != SpectralMode::Ol490 || !r.commanded_nm) return OkStatus();
  return setUpLights(r);
}

}  // namespace mvhsi::daemon
