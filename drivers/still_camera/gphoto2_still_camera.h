// SPDX-License-Identifier: Apache-2.0
// StillCamera over libgphoto2 (through the Gphoto2Library seam): PTP cameras (Canon, Nikon, … with remote
// capture) and the Pentax DSLRs of the `pentax` camlib (USB mass-storage mode, SCSI pass-through). Exposure
// settings go through config widgets whose names and values the rig config gives (they differ per camlib
// and maker); a picture is every file the camera writes for it (JPEG, raw), downloaded unchanged into
// StillImage::camera_files, the JPEG decoded into `rgb`, optionally deleted from the card. Capture modes:
//   capture   gp_camera_capture, the remaining files of a RAW+JPEG shot as FileAdded events (ptp2, pentax)
//   trigger   gp_camera_trigger_capture, every file as a FileAdded event
//   external  the shutter is released by something else (cable release, a GPIO line); capture() waits for
//             new files in `folder` (any camlib with file access, e.g. Directory Browse on a folder)
// Nothing here has met a real camera: see docs/drivers/gphoto2.md for what still needs a bench.
#pragma once

#include <map>
#include <mutex>
#include <optional>
#include <set>

#include "core/base/clock.h"
#include "drivers/common/device_base.h"
#include "drivers/still_camera/gphoto2_widget_values.h"
#include "drivers/still_camera/still_camera.h"
#include "drivers/transport/gphoto2_camera.h"
#include "drivers/transport/usb_device.h"

namespace mvhsi::drivers {

enum class Gphoto2CaptureMode { Capture, Trigger, External };

struct Gphoto2StillCameraConfig {
  std::string id = "dslr";
  GpConnection connection;  // camera (model) and port; empty parts are autodetected
  Gphoto2CaptureMode mode = Gphoto2CaptureMode::Capture;
  std::string folder = "/";  // external mode: the folder new files appear in
  // Config widgets (empty: leave that setting as the camera has it).
  std::string iso_widget = "iso";
  std::string shutter_widget = "shutterspeed";
  std::string aperture_widget = "aperture";
  std::string format_widget = "imageformat";
  std::string format_jpeg = "JPEG";     // format_widget's value for JPEG only
  std::string format_raw = "RAW+JPEG";  // … for raw plus JPEG (the JPEG gives `rgb`)
  bool delete_from_card = false;
  double capture_timeout_ms = 30000;  // trigger/external: until the first file; capture: the call itself
  double event_drain_ms = 3000;       // after the first file, for the rest of a RAW+JPEG shot
  double poll_ms = 200;               // external mode: folder listing period
  cv::Size image_size{4288, 2848};    // imageSize() until the first picture gives the real one
  StillSettings initial;
  // Where each key was set ("rig.yaml:14: devices.dslr.aperture_widget"), so open()'s errors point there.
  std::map<std::string, std::string> where;
};

class Gphoto2StillCamera final : public DeviceBase<StillCamera> {
 public:
  // `usb` (optional) lists the camera makers' devices present when no camera is found.
  Gphoto2StillCamera(Gphoto2StillCameraConfig config, std::shared_ptr<Gphoto2Library> library,
                     std::shared_ptr<UsbBus> usb, Clock& clock);
  ~Gphoto2StillCamera() override { close(); }

  cv::Size imageSize() const override;
  StatusOr<StillSettings> configure(const StillSettings& settings) override;
  StillSettings settings() const override;
  Status expose(std::stop_token cancel = {}) override;
  StatusOr<StillImage> download() override;
  StatusOr<cv::Mat> liveViewFrame(int max_side = 640) override;

 private:
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override;
  Status connectLocked();
  Status checkWidgetsLocked();
  StatusOr<StillSettings> applyLocked(const StillSettings& wanted);
  Status setExposureLocked(const std::string& key, const std::string& widget, ExposureSetting which,
                           double value, double& actual);
  StatusOr<std::vector<GpFilePath>> shootLocked(bool want_raw, std::stop_token cancel);
  Status collectEventsLocked(std::vector<GpFilePath>& files, bool want_raw, double first_wait_ms);
  StatusOr<std::vector<GpFilePath>> waitForNewFilesLocked(bool want_raw, std::stop_token cancel);
  StatusOr<std::set<std::string>> folderListingLocked();
  StatusOr<StillImage> downloadLocked(const std::vector<GpFilePath>& files, bool want_raw);
  std::string model() const;          // the connected camera's model, for messages
  Status lost(const Status& status);  // a transport error: Disconnected on Unavailable, prefixed message
  std::string at(const std::string& key) const;
  void registerProperties();
  Status setSetting(const std::function<void(StillSettings&)>& change);

  Gphoto2StillCameraConfig config_;
  std::shared_ptr<Gphoto2Library> library_;
  std::shared_ptr<UsbBus> usb_;
  Clock& clock_;
  // Lock order: io_mutex_, then mutex_. A capture holds io_mutex_ for seconds; property getters take only
  // mutex_, so they never wait for the camera.
  std::mutex io_mutex_;  // serialises calls into the camera; guards camera_ and what follows it
  std::unique_ptr<Gphoto2Camera> camera_;
  std::set<std::string> seen_files_;  // external mode: the folder's files before the shot
  // The shot expose() took, waiting for download(): its files on the card, settings and time.
  struct PendingShot {
    std::vector<GpFilePath> files;
    StillSettings settings;
    Clock::WallTime captured_at;
  };
  std::optional<PendingShot> pending_;
  uint64_t shots_ = 0;
  mutable std::mutex mutex_;  // guards the cached state below
  StillSettings settings_;
  cv::Size image_size_;
  std::string camera_model_;
  std::string port_;
  bool can_delete_ = true;
  bool delete_from_card_ = false;
};

// "image/jpeg" for .jpg/.jpeg, the raw formats' MIME types by extension, else application/octet-stream.
std::string mimeTypeForFile(std::string_view name);
bool isJpegFile(std::string_view name);

}  // namespace mvhsi::drivers
