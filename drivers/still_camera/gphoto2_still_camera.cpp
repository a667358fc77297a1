// SPDX-License-Identifier: Apache-2.0
#include "drivers/still_camera/gphoto2_still_camera.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace mvhsi::drivers {

using Code = absl::StatusCode;

namespace {

std::string lowerExtension(std::string_view name) {
  const size_t dot = name.rfind('.');
  std::string ext(dot == std::string_view::npos ? "" : name.substr(dot + 1));
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext;
}

// USB vendor ids of the camera makers libgphoto2 drives, for the "no camera" message.
const std::vector<uint16_t> kCameraVendors = {
    0x04a9 /* Canon */, 0x04b0 /* Nikon */,    0x0a17 /* Pentax */,  0x25fb /* Ricoh-Pentax */,
    0x054c /* Sony */,  0x04cb /* Fujifilm */, 0x07b4 /* Olympus */, 0x04da /* Panasonic */};

DeviceInfo makeInfo(const Gphoto2StillCameraConfig& c) {
  return DeviceInfo{
      .id = c.id,
      .kind = DeviceKind::StillCamera,
      .backend = "gphoto2",
      .model = c.connection.model.empty() ? "gphoto2 camera (autodetected)" : c.connection.model,
      .serial = "",
      .firmware = ""};
}

}  // namespace

bool isJpegFile(std::string_view name) {
  const std::string ext = lowerExtension(name);
  return ext == "jpg" || ext == "jpeg";
}

std::string mimeTypeForFile(std::string_view name) {
  static const std::map<std::string, std::string> kTypes = {
      {"jpg", "image/jpeg"},          {"jpeg", "image/jpeg"},          {"pef", "image/x-pentax-pef"},
      {"dng", "image/x-adobe-dng"},   {"cr2", "image/x-canon-cr2"},    {"cr3", "image/x-canon-cr3"},
      {"nef", "image/x-nikon-nef"},   {"arw", "image/x-sony-arw"},     {"raf", "image/x-fuji-raf"},
      {"orf", "image/x-olympus-orf"}, {"rw2", "image/x-panasonic-rw2"}};
  auto it = kTypes.find(lowerExtension(name));
  return it == kTypes.end() ? "application/octet-stream" : it->second;
}

Gphoto2StillCamera::Gphoto2StillCamera(Gphoto2StillCameraConfig config,
                                       std::shared_ptr<Gphoto2Library> library, std::shared_ptr<UsbBus> usb,
                                       Clock& clock)
    : DeviceBase<StillCamera>(makeInfo(config)),
      config_(std::move(config)),
      library_(std::move(library)),
      usb_(std::move(usb)),
      clock_(clock),
      settings_(config_.initial),
      image_size_(config_.image_size),
      port_(config_.connection.port),
      delete_from_card_(config_.delete_from_card) {
  registerProperties();
}

std::string Gphoto2StillCamera::at(const std::string& key) const {
  auto it = config_.where.find(key);
  return it == config_.where.end() ? key : it->second;
}

Status Gphoto2StillCamera::lost(const Status& status) {
  if (status.code() == Code::kUnavailable) {
    camera_.reset();  // the session is dead; open() starts a new one
    pending_.reset();
    setState(DeviceState::Disconnected);
  }
  return annotate(status, who());
}

std::string Gphoto2StillCamera::model() const {
  std::lock_guard lock(mutex_);
  return camera_model_;
}

Status Gphoto2StillCamera::doOpen(std::stop_token) {
  std::lock_guard io(io_mutex_);
  Status st = connectLocked();
  if (st.ok()) st = checkWidgetsLocked();
  if (st.ok()) {
    auto applied = applyLocked(settings());
    st = applied.ok() ? OkStatus() : annotate(applied.status(), "initial settings");
    if (applied.ok()) {
      std::lock_guard lock(mutex_);
      settings_ = *applied;
    }
  }
  if (st.ok() && config_.mode == Gphoto2CaptureMode::External) {
    auto listing = folderListingLocked();
    if (listing.ok()) seen_files_ = std::move(*listing);
    st = listing.status();
  }
  if (!st.ok()) {
    camera_.reset();
    setState(st.code() == Code::kUnavailable ? DeviceState::Disconnected : DeviceState::Error);
    return annotate(st, who());
  }
  return OkStatus();
}

Status Gphoto2StillCamera::connectLocked() {
  auto cam = library_->open(config_.connection);
  if (!cam.ok()) {
    std::string hint;
    if (usb_ && (cam.status().code() == Code::kUnavailable || cam.status().code() == Code::kNotFound)) {
      auto makers = usb_->byVendor(kCameraVendors);
      if (makers.ok() && makers->empty())
        hint =
            "; no USB device of a camera maker is present (Canon, Nikon, Pentax, Sony, Fujifilm, Olympus, "
            "Panasonic): check the cable, that the camera is on, and its USB mode";
      else if (makers.ok())
        hint = fmt::format("; camera makers' USB devices present: {}", fmt::join(
                                                                           [&] {
                                                                             std::vector<std::string> d;
                                                                             for (const auto& m : *makers)
                                                                               d.push_back(m.describe());
                                                                             return d;
                                                                           }(),
                                                                           "; "));
    }
    const std::string key = config_.connection.port.empty() ? "camera" : "port";
    return Status(cam.status().code(), fmt::format("{}: {}{}", at(key), messageOf(cam.status()), hint));
  }
  camera_ = std::move(*cam);
  const GpAbilities& a = camera_->abilities();
  bool delete_from_card = false;
  {
    std::lock_guard lock(mutex_);
    camera_model_ = a.model;
    port_ = camera_->port();
    can_delete_ = a.delete_files;
    delete_from_card = delete_from_card_;
  }
  setIdentity(a.model, "", "");
  if (config_.mode == Gphoto2CaptureMode::Capture && !a.capture_image)
    return absl::FailedPreconditionError(
        fmt::format("{}: {} (camlib {}) cannot capture remotely{}: set capture_mode to {}",
                    at("capture_mode"), a.model, a.driver, a.trigger_capture ? " with gp_camera_capture" : "",
                    a.trigger_capture ? "trigger" : "external"));
  if (config_.mode == Gphoto2CaptureMode::Trigger && !a.trigger_capture)
    return absl::FailedPreconditionError(
        fmt::format("{}: {} (camlib {}) has no trigger capture: set capture_mode to {}", at("capture_mode"),
                    a.model, a.driver, a.capture_image ? "capture" : "external"));
  if (delete_from_card && !a.delete_files)
    return absl::FailedPreconditionError(
        fmt::format("{}: {} (camlib {}) cannot delete files: set it to false", at("delete_from_card"),
                    a.model, a.driver));
  return OkStatus();
}

Status Gphoto2StillCamera::checkWidgetsLocked() {
  const std::pair<const char*, const std::string*> widgets[] = {{"iso_widget", &config_.iso_widget},
                                                                {"shutter_widget", &config_.shutter_widget},
                                                                {"aperture_widget", &config_.aperture_widget},
                                                                {"format_widget", &config_.format_widget}};
  for (const auto& [key, name] : widgets) {
    if (name->empty()) continue;
    auto w = camera_->widget(*name);
    if (w.status().code() == Code::kNotFound)
      return absl::InvalidArgumentError(
          fmt::format("{}: {}; set {} to one of them, or to '' to leave it as the "
                      "camera has it",
                      at(key), messageOf(w.status()), key));
    MVHSI_RETURN_IF_ERROR(w.status());
    if (std::string_view(key) != "format_widget" || w->choices.empty()) continue;
    for (const auto& [value_key, value] :
         {std::pair("format_jpeg", &config_.format_jpeg), std::pair("format_raw", &config_.format_raw)})
      if (std::find(w->choices.begin(), w->choices.end(), *value) == w->choices.end())
        return absl::InvalidArgumentError(fmt::format("{}: widget '{}' has no choice '{}' (it offers: {})",
                                                      at(value_key), *name, *value,
                                                      fmt::join(w->choices, ", ")));
  }
  return OkStatus();
}

Status Gphoto2StillCamera::setExposureLocked(const std::string& key, const std::string& widget,
                                             ExposureSetting which, double value, double& actual) {
  if (widget.empty()) return OkStatus();
  MVHSI_ASSIGN_OR_RETURN(GpWidget w, camera_->widget(widget));
  auto text = widgetValueFor(w, which, value);
  if (!text.ok())
    return Status(text.status().code(), fmt::format("{} ({})", messageOf(text.status()), at(key)));
  if (*text != w.value) MVHSI_RETURN_IF_ERROR(camera_->setWidget(widget, *text));
  // Read back: the camera may round (or refuse silently, as a mode dial does).
  MVHSI_ASSIGN_OR_RETURN(GpWidget now, camera_->widget(widget));
  const auto parsed = parseSetting(which, now.value);
  actual = parsed.value_or(value);
  return OkStatus();
}

StatusOr<StillSettings> Gphoto2StillCamera::applyLocked(const StillSettings& wanted) {
  StillSettings s = wanted;
  double iso = wanted.iso;
  MVHSI_RETURN_IF_ERROR(
      setExposureLocked("iso_widget", config_.iso_widget, ExposureSetting::Iso, wanted.iso, iso));
  s.iso = int(std::lround(iso));
  MVHSI_RETURN_IF_ERROR(setExposureLocked("shutter_widget", config_.shutter_widget, ExposureSetting::Shutter,
                                          wanted.shutter_s, s.shutter_s));
  MVHSI_RETURN_IF_ERROR(setExposureLocked("aperture_widget", config_.aperture_widget,
                                          ExposureSetting::Aperture, wanted.aperture_f, s.aperture_f));
  if (!config_.format_widget.empty()) {
    const std::string& value = wanted.raw ? config_.format_raw : config_.format_jpeg;
    MVHSI_ASSIGN_OR_RETURN(GpWidget w, camera_->widget(config_.format_widget));
    if (w.value != value) MVHSI_RETURN_IF_ERROR(camera_->setWidget(config_.format_widget, value));
  }
  return s;
}

void Gphoto2StillCamera::doClose() noexcept {
  std::lock_guard io(io_mutex_);
  camera_.reset();  // gp_camera_exit: releases the USB interface (a DSLR has no unsafe state to leave)
  pending_.reset();
}

cv::Size Gphoto2StillCamera::imageSize() const {
  std::lock_guard lock(mutex_);
  return image_size_;
}

StatusOr<StillSettings> Gphoto2StillCamera::configure(const StillSettings& settings) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard io(io_mutex_);
  if (!camera_) return error(Code::kUnavailable, "the camera session has gone: reopen it");
  auto applied = applyLocked(settings);
  if (!applied.ok()) return lost(applied.status());
  std::lock_guard lock(mutex_);
  settings_ = *applied;
  return settings_;
}

StillSettings Gphoto2StillCamera::settings() const {
  std::lock_guard lock(mutex_);
  return settings_;
}

}  // namespace mvhsi::drivers
