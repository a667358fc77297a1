// SPDX-License-Identifier: Apache-2.0
// Gphoto2StillCamera's picture path: fire (capture, trigger or wait for an external release), collect every
// file of the shot, download, decode the JPEG, optionally delete from the card; live view; properties.
#include <fmt/format.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/still_camera/gphoto2_still_camera.h"

namespace mvhsi::drivers {

using Code = absl::StatusCode;

namespace {

using Ms = std::chrono::milliseconds;
constexpr Ms kEventSlice{500};  // one gp_camera_wait_for_event call: short, so a cancel is seen

bool complete(const std::vector<GpFilePath>& files, bool want_raw) {
  const bool jpeg = std::any_of(files.begin(), files.end(), [](const auto& f) { return isJpegFile(f.name); });
  const bool raw = std::any_of(files.begin(), files.end(), [](const auto& f) { return !isJpegFile(f.name); });
  return jpeg && (raw || !want_raw);
}

Ms toMs(double ms) { return Ms(std::max<int64_t>(0, int64_t(ms))); }

}  // namespace

// Waits for FileAdded events until the shot is complete, CaptureComplete arrives with it complete, or the
// wait runs out. The budget is counted in the camera's own waits (not the clock), as a real wait takes real
// time whichever Clock is injected.
Status Gphoto2StillCamera::collectEventsLocked(std::vector<GpFilePath>& files, bool want_raw,
                                               double wait_ms) {
  Ms left = toMs(wait_ms);
  while (!complete(files, want_raw) && left > Ms::zero()) {
    const Ms slice = std::min(left, kEventSlice);
    MVHSI_ASSIGN_OR_RETURN(GpEvent e, camera_->waitForEvent(slice));
    if (e.type == GpEventType::FileAdded) {
      if (std::find(files.begin(), files.end(), e.path) == files.end()) files.push_back(e.path);
      left = toMs(config_.event_drain_ms);  // the next file of the shot gets the drain period again
    } else if (e.type == GpEventType::Timeout) {
      left -= slice;
    } else if (e.type == GpEventType::CaptureComplete && !files.empty()) {
      left = std::min(left, toMs(config_.event_drain_ms));
    }
  }
  return OkStatus();
}

StatusOr<std::set<std::string>> Gphoto2StillCamera::folderListingLocked() {
  auto names = camera_->listFiles(config_.folder);
  if (!names.ok())
    return Status(names.status().code(), fmt::format("{}: {}", at("folder"), messageOf(names.status())));
  return std::set<std::string>(names->begin(), names->end());
}

StatusOr<std::vector<GpFilePath>> Gphoto2StillCamera::waitForNewFilesLocked(bool want_raw,
                                                                            std::stop_token cancel) {
  std::vector<GpFilePath> files;
  const Clock::TimePoint deadline =
      clock_.now() + std::chrono::duration_cast<Clock::Duration>(
                         std::chrono::duration<double, std::milli>(config_.capture_timeout_ms));
  Clock::TimePoint drain_until = Clock::TimePoint::max();
  for (;;) {
    MVHSI_ASSIGN_OR_RETURN(std::set<std::string> now, folderListingLocked());
    for (const std::string& name : now) {
      if (seen_files_.count(name)) continue;
      files.push_back({config_.folder, name});
      seen_files_.insert(name);
      drain_until = clock_.now() + std::chrono::duration_cast<Clock::Duration>(
                                       std::chrono::duration<double, std::milli>(config_.event_drain_ms));
    }
    if (complete(files, want_raw) || (!files.empty() && clock_.now() >= drain_until)) return files;
    if (files.empty() && clock_.now() >= deadline)
      return absl::DeadlineExceededError(
          fmt::format("no new file in {} within {:.1f} s (capture_mode external: was the shutter released?)",
                      config_.folder, config_.capture_timeout_ms / 1000.0));
    if (!clock_.sleepFor(std::chrono::duration_cast<Clock::Duration>(
                             std::chrono::duration<double, std::milli>(config_.poll_ms)),
                         cancel))
      return absl::AbortedError("capture cancelled while waiting for the external release");
  }
}

StatusOr<std::vector<GpFilePath>> Gphoto2StillCamera::shootLocked(bool want_raw, std::stop_token cancel) {
  std::vector<GpFilePath> files;
  switch (config_.mode) {
    case Gphoto2CaptureMode::Capture: {
      MVHSI_ASSIGN_OR_RETURN(GpFilePath first, camera_->capture());
      files.push_back(first);
      MVHSI_RETURN_IF_ERROR(collectEventsLocked(files, want_raw, config_.event_drain_ms));
      break;
    }
    case Gphoto2CaptureMode::Trigger:
      MVHSI_RETURN_IF_ERROR(camera_->triggerCapture());
      MVHSI_RETURN_IF_ERROR(collectEventsLocked(files, want_raw, config_.capture_timeout_ms));
      if (files.empty())
        return absl::DeadlineExceededError(fmt::format(
            "no file from the camera within {:.1f} s of the trigger", config_.capture_timeout_ms / 1000.0));
      break;
    case Gphoto2CaptureMode::External:
      return waitForNewFilesLocked(want_raw, std::move(cancel));
  }
  return files;
}

StatusOr<StillImage> Gphoto2StillCamera::downloadLocked(const std::vector<GpFilePath>& files, bool want_raw) {
  StillImage image;
  for (const GpFilePath& f : files) {
    auto bytes = camera_->download(f);
    if (!bytes.ok()) return lost(bytes.status());
    image.camera_files.push_back(
        StillFile{.name = f.name, .mime_type = mimeTypeForFile(f.name), .bytes = std::move(*bytes)});
  }
  for (const StillFile& f : image.camera_files) {
    if (!isJpegFile(f.name) || !image.rgb.empty()) continue;
    try {
      image.rgb = cv::imdecode(f.bytes, cv::IMREAD_COLOR);
    } catch (const cv::Exception& e) {
      return errorf(Code::kDataLoss, "{} is not a readable JPEG: {}", f.name, e.what());
    }
    if (image.rgb.empty())
      return errorf(Code::kDataLoss,
                    "{} ({} bytes) is not a readable JPEG (a corrupt transfer?): shoot again", f.name,
                    f.bytes.size());
  }
  std::vector<std::string> names;
  for (const auto& f : files) names.push_back(f.name);
  if (image.rgb.empty())
    return errorf(Code::kFailedPrecondition,
                  "the camera wrote no JPEG ({}): set its image format to JPEG or RAW+JPEG ({} and {})",
                  fmt::join(names, ", "), at("format_jpeg"), at("format_raw"));
  if (want_raw && image.camera_files.size() < 2)
    return errorf(Code::kFailedPrecondition, "a raw file was asked for but the camera wrote only {} ({})",
                  fmt::join(names, ", "), at("format_raw"));
  image.metadata["camera_files"] = fmt::format("{}", fmt::join(names, ","));
  bool delete_from_card = false;
  {
    std::lock_guard lock(mutex_);
    delete_from_card = delete_from_card_;
  }
  if (delete_from_card) {
    std::vector<std::string> failed;
    for (const GpFilePath& f : files)
      if (Status st = camera_->deleteFile(f); !st.ok()) failed.push_back(messageOf(st));
    if (!failed.empty()) image.metadata["card_delete_error"] = fmt::format("{}", fmt::join(failed, "; "));
  }
  return image;
}

// The camera writes the files of a shot as it takes it, so "exposed" is "its files are on the card";
// download() then fetches them while the caller goes on.
Status Gphoto2StillCamera::expose(std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  if (cancel.stop_requested()) return error(Code::kAborted, "capture cancelled before the shutter");
  std::lock_guard io(io_mutex_);
  if (!camera_) return error(Code::kUnavailable, "the camera session has gone: reopen it");
  if (pending_)
    return error(Code::kFailedPrecondition,
                 "the last picture has not been downloaded yet (download() first)");
  const StillSettings s = settings();
  setState(DeviceState::Busy);
  const Clock::WallTime captured_at = clock_.wallNow();
  auto files = shootLocked(s.raw, cancel);
  if (!files.ok()) {
    setState(DeviceState::Ready);
    if (files.status().code() == Code::kUnimplemented)
      return errorf(Code::kFailedPrecondition, "{} cannot capture this way ({}): set {} to another mode",
                    model(), messageOf(files.status()), at("capture_mode"));
    return lost(files.status());
  }
  pending_ = PendingShot{.files = std::move(*files), .settings = s, .captured_at = captured_at};
  return OkStatus();
}

StatusOr<StillImage> Gphoto2StillCamera::download() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard io(io_mutex_);
  if (!pending_) return error(Code::kFailedPrecondition, "no picture to download (expose() first)");
  const PendingShot shot = std::move(*pending_);
  pending_.reset();
  if (!camera_) return error(Code::kUnavailable, "the camera session has gone: reopen it");
  auto image = downloadLocked(shot.files, shot.settings.raw);
  if (state() == DeviceState::Busy) setState(DeviceState::Ready);
  if (!image.ok()) return image.status();
  image->bit_depth = 8;
  image->settings = shot.settings;
  image->captured_at = shot.captured_at;
  image->metadata["camera_model"] = model();
  image->metadata["port"] = camera_->port();
  image->metadata["shot"] = std::to_string(++shots_);
  std::lock_guard lock(mutex_);
  image_size_ = image->rgb.size();
  return image;
}

StatusOr<cv::Mat> Gphoto2StillCamera::liveViewFrame(int max_side) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  if (max_side < 16) return errorf(Code::kInvalidArgument, "live view size {} too small (≥ 16)", max_side);
  std::lock_guard io(io_mutex_);
  if (!camera_) return error(Code::kUnavailable, "the camera session has gone: reopen it");
  if (!camera_->abilities().capture_preview)
    return errorf(Code::kUnimplemented, "{} has no live view through libgphoto2", model());
  auto jpeg = camera_->capturePreview();
  if (!jpeg.ok()) return lost(jpeg.status());
  cv::Mat frame;
  try {
    frame = cv::imdecode(*jpeg, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    return errorf(Code::kDataLoss, "live-view frame is not a readable JPEG: {}", e.what());
  }
  if (frame.empty()) return error(Code::kDataLoss, "live-view frame is not a readable JPEG");
  const double scale = std::min(1.0, double(max_side) / std::max(frame.cols, frame.rows));
  if (scale < 1.0) cv::resize(frame, frame, cv::Size(), scale, scale, cv::INTER_AREA);
  return frame;
}

Status Gphoto2StillCamera::setSetting(const std::function<void(StillSettings&)>& change) {
  StillSettings s = settings();
  change(s);
  if (state() == DeviceState::Closed) {  // applied at open()
    std::lock_guard lock(mutex_);
    settings_ = s;
    return OkStatus();
  }
  return configure(s).status();
}

void Gphoto2StillCamera::registerProperties() {
  PropertySet& p = properties();
  p.add(
      {.name = "iso",
       .type = PropertyType::Int,
       .description = "ISO speed (snaps to the camera's choices)",
       .min = 25,
       .max = 409600},
      [this] { return PropertyValue(int64_t(settings().iso)); },
      [this](const PropertyValue& v) {
        return setSetting([&](StillSettings& s) { s.iso = int(std::get<int64_t>(v)); });
      });
  p.add(
      {.name = "shutter_s",
       .type = PropertyType::Double,
       .unit = "s",
       .description = "shutter time (snaps to the camera's choices)",
       .min = 1e-5,
       .max = 3600},
      [this] { return PropertyValue(settings().shutter_s); },
      [this](const PropertyValue& v) {
        return setSetting([&](StillSettings& s) { s.shutter_s = std::get<double>(v); });
      });
  p.add(
      {.name = "aperture_f",
       .type = PropertyType::Double,
       .description = "f-number (snaps to the camera's choices)",
       .min = 0.5,
       .max = 128},
      [this] { return PropertyValue(settings().aperture_f); },
      [this](const PropertyValue& v) {
        return setSetting([&](StillSettings& s) { s.aperture_f = std::get<double>(v); });
      });
  p.add(
      {.name = "raw", .type = PropertyType::Bool, .description = "also keep the camera's raw file"},
      [this] { return PropertyValue(settings().raw); },
      [this](const PropertyValue& v) {
        return setSetting([&](StillSettings& s) { s.raw = std::get<bool>(v); });
      });
  p.add(
      {.name = "delete_from_card",
       .type = PropertyType::Bool,
       .description = "delete each picture from the card once downloaded"},
      [this] {
        std::lock_guard lock(mutex_);
        return PropertyValue(delete_from_card_);
      },
      [this](const PropertyValue& v) {
        std::lock_guard lock(mutex_);
        if (std::get<bool>(v) && !can_delete_)
          return errorf(Code::kFailedPrecondition, "{} cannot delete files", camera_model_);
        delete_from_card_ = std::get<bool>(v);
        return OkStatus();
      });
  p.add({.name = "camera_model",
         .type = PropertyType::String,
         .description = "model as libgphoto2 names it",
         .read_only = true},
        [this] {
          std::lock_guard lock(mutex_);
          return PropertyValue(camera_model_);
        });
  p.add({.name = "port",
         .type = PropertyType::String,
         .description = "libgphoto2 port of the camera",
         .read_only = true},
        [this] {
          std::lock_guard lock(mutex_);
          return PropertyValue(port_);
        });
  p.add({.name = "image_width",
         .type = PropertyType::Int,
         .unit = "px",
         .description = "image width",
         .read_only = true},
        [this] { return PropertyValue(int64_t(imageSize().width)); });
  p.add({.name = "image_height",
         .type = PropertyType::Int,
         .unit = "px",
         .description = "image height",
         .read_only = true},
        [this] { return PropertyValue(int64_t(imageSize().height)); });
}

}  // namespace mvhsi::drivers
