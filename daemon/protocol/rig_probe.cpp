// SPDX-License-Identifier: Apache-2.0
#include "daemon/protocol/rig_probe.h"

#include <algorithm>

namespace mvhsi::daemon::protocol {

using drivers::DeviceState;

namespace {

std::chrono::nanoseconds seconds(double s) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s));
}

bool isOpen(const drivers::Device* d) {
  return d->state() == DeviceState::Ready || d->state() == DeviceState::Busy;
}

}  // namespace

std::vector<LostDevice> RigProbe::lostDevices(const CaptureSpec& spec) {
  const RigDevices d = devices_.rigDevices();
  const bool lctf = spec.mode.value_or(config_.mode) == SpectralMode::Lctf;
  std::vector<std::pair<const char*, drivers::Device*>> needed = {{"ccd", d.ccd}};
  if (spec.content == Content::Full) needed.emplace_back("dslr", d.dslr);
  if (lctf) {
    needed.emplace_back("lctf", d.lctf);
    needed.emplace_back("lamp", d.lamp);
  } else {
    needed.emplace_back("ol490", d.ol490);
  }
  std::vector<LostDevice> lost;
  for (const auto& [role, dev] : needed) {
    if (!dev) continue;  // not configured: the capture itself says so
    if (isOpen(dev)) continue;
    // A replugged device is back once it opens again.
    Status st = dev->open();
    if (!st.ok())
      lost.push_back({role, fmt::format("{} is {} and does not reopen ({})", role,
                                        drivers::toString(dev->state()), messageOf(st))});
  }
  return lost;
}

template <typename F>
auto RigProbe::holding(F&& probe) -> decltype(probe()) {
  const RigDevices d = devices_.rigDevices();
  if (!d.ccd) return absl::FailedPreconditionError("the rig has no 'ccd' device to probe with");
  devices_.acquisition().acquire();
  devices_.setCaptureActive(true);
  const drivers::FrameSettings before = d.ccd->settings();
  std::vector<std::pair<drivers::LightSource*, bool>> lights;
  for (drivers::LightSource* l : {d.lamp, d.ol490})
    if (l && isOpen(l))
      if (auto on = l->outputOn(); on.ok()) lights.emplace_back(l, *on);
  auto result = probe();
  (void)d.ccd->configure(before);
  for (auto& [l, on] : lights) (void)l->setOutput(on);
  devices_.setCaptureActive(false);
  devices_.acquisition().release();
  return result;
}

StatusOr<drivers::Frame> RigProbe::snap(double exposure_s, std::stop_token cancel) {
  drivers::FrameCamera* ccd = devices_.rigDevices().ccd;
  drivers::FrameSettings s = ccd->settings();
  // Probes may be shorter than a capture's bands (a quick dark frame), never longer than the config allows.
  s.exposure_s = std::min(exposure_s > 0 ? exposure_s : config_.exposure_s, config_.exposure_max_s);
  MVHSI_RETURN_IF_ERROR(ccd->configure(s).status());
  return ccd->snap(seconds(s.exposure_s + config_.frame_timeout_margin_s), cancel);
}

Status RigProbe::lightsOff(std::stop_token cancel) {
  const RigDevices d = devices_.rigDevices();
  for (drivers::LightSource* l : {d.lamp, d.ol490})
    if (l && isOpen(l)) MVHSI_RETURN_IF_ERROR(l->setOutput(false));
  for (drivers::LightSource* l : {d.lamp, d.ol490})
    if (l && isOpen(l)) MVHSI_RETURN_IF_ERROR(l->waitSettled(seconds(config_.settle_timeout_s), cancel));
  return OkStatus();
}

StatusOr<double> RigProbe::darkLevel(double exposure_s, std::stop_token cancel) {
  return holding([&]() -> StatusOr<double> {
    MVHSI_RETURN_IF_ERROR(lightsOff(cancel));
    MVHSI_ASSIGN_OR_RETURN(drivers::Frame f, snap(exposure_s, cancel));
    return cv::mean(f.pixels)[0];
  });
}

StatusOr<cv::Mat> RigProbe::frame(const CaptureSpec& spec, double wavelength_nm, double exposure_s,
                                  std::stop_token cancel) {
  const RigDevices d = devices_.rigDevices();
  const double nm = wavelength_nm > 0 ? wavelength_nm : config_.wavelengths_nm.front();
  const auto timeout = seconds(config_.settle_timeout_s);
  const bool lctf = spec.mode.value_or(config_.mode) == SpectralMode::Lctf;
  if (lctf ? (!d.lctf || !d.lamp) : !d.ol490)
    return absl::FailedPreconditionError(
        fmt::format("the rig lacks the {} the motion probe needs", lctf ? "lctf and lamp" : "ol490"));
  return holding([&]() -> StatusOr<cv::Mat> {
    if (d.white_target) MVHSI_RETURN_IF_ERROR(d.white_target->place(drivers::Target::Scene, cancel));
    if (lctf) {
      if (d.ol490 && isOpen(d.ol490)) MVHSI_RETURN_IF_ERROR(d.ol490->setOutput(false));
      MVHSI_RETURN_IF_ERROR(d.lamp->setOutput(true));
      MVHSI_RETURN_IF_ERROR(d.lctf->setWavelength(nm));
      MVHSI_RETURN_IF_ERROR(d.lamp->waitSettled(timeout, cancel));
      MVHSI_RETURN_IF_ERROR(d.lctf->waitSettled(timeout, cancel));
    } else {
      if (d.lamp && isOpen(d.lamp)) MVHSI_RETURN_IF_ERROR(d.lamp->setOutput(false));
      MVHSI_RETURN_IF_ERROR(
          d.ol490->setBand(nm, std::max(config_.ol490_bandwidth_nm, d.ol490->range().resolution_nm)));
      MVHSI_RETURN_IF_ERROR(d.ol490->setOutput(true));
      MVHSI_RETURN_IF_ERROR(d.ol490->waitSettled(timeout, cancel));
    }
    MVHSI_ASSIGN_OR_RETURN(drivers::Frame f, snap(exposure_s, cancel));
    return f.pixels;
  });
}

}  // namespace mvhsi::daemon::protocol
