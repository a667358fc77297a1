// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <map>
#include <opencv2/core.hpp>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "drivers/common/device.h"

namespace mvhsi::drivers {

// Exposure settings of a still (DSLR) camera. Real cameras support discrete stops: configure() snaps to the
// nearest supported value and returns what is actually used.
struct StillSettings {
  int iso = 200;                // ISO speed, 100..6400 typical
  double shutter_s = 1.0 / 60;  // exposure time, seconds
  double aperture_f = 8.0;      // f-number
  bool raw = false;             // also return the raw Bayer mosaic
};

// A file exactly as the camera wrote it (JPEG, PEF, DNG, CR2, NEF, …), kept byte for byte so the raw file is
// the camera's own.
struct StillFile {
  std::string name{};       // as the camera named it: "IMG_0042.CR2", "capt0001.pef"
  std::string mime_type{};  // "image/jpeg", "image/x-pentax-pef", … ("application/octet-stream" if unknown)
  std::vector<uint8_t> bytes{};
};

struct StillImage {
  cv::Mat rgb;                 // full resolution, CV_8UC3 or CV_16UC3, channels in OpenCV (B,G,R) order
  int bit_depth = 8;           // significant bits per channel in `rgb`
  std::optional<cv::Mat> raw;  // CV_16UC1 Bayer mosaic when settings.raw
  std::string bayer_pattern;   // "RGGB", … when raw is set
  StillSettings settings;      // settings the camera actually used
  std::chrono::system_clock::time_point captured_at;
  std::map<std::string, std::string> metadata;  // EXIF-like: lens, focal length, camera serial, …
  // Real cameras: every file the camera wrote for this picture, unchanged (the JPEG `rgb` was decoded from,
  // and the raw file when settings.raw). Empty for the simulator, which fills `raw` instead.
  std::vector<StillFile> camera_files{};
};

// The multiview camera (paper: Pentax K-x, 4288×2848, 18 mm lens, shot through the mirror tube).
class StillCamera : public Device {
 public:
  // Full-resolution image size in pixels (4288×2848 for the K-x). Valid before open(): the config's value
  // until open() learns the camera's own, then that (cached: no call to the camera).
  virtual cv::Size imageSize() const = 0;

  // OutOfRange if a value lies outside what the camera supports at all; otherwise snaps to the nearest stop.
  virtual StatusOr<StillSettings> configure(const StillSettings& settings) = 0;
  virtual StillSettings settings() const = 0;

  // Takes one picture: returns once the shutter has closed (about shutter lag + shutter time), the picture
  // still in the camera. Aborted if `cancel` is requested before the shutter opens; once open, the picture
  // is finished. FailedPrecondition while an earlier picture waits for download().
  virtual Status expose(std::stop_token cancel = {}) = 0;
  // The picture expose() took, once it is transferred (a camera transfers on its own after the shutter
  // closed, so the caller may do other work in between: the spectral sweep starts during the download).
  // The transfer cannot be cut short, so there is no cancel. FailedPrecondition without a picture.
  virtual StatusOr<StillImage> download() = 0;
  // When download() of the picture expose() took stops having to wait for the camera, on the rig's clock;
  // nullopt when there is nothing to wait for (gphoto2: the files are on the card once expose() returns and
  // download() is the transfer) or no picture. The sequencer starts the download on a thread of its own then.
  virtual std::optional<Clock::TimePoint> pictureReadyAt() const { return std::nullopt; }

  // expose() then download().
  StatusOr<StillImage> capture(std::stop_token cancel = {});

  // A downscaled live-view frame (CV_8UC3, longest side ≤ max_side) for positioning the subject.
  // Unimplemented for cameras without live view.
  virtual StatusOr<cv::Mat> liveViewFrame(int max_side = 640) = 0;
};

}  // namespace mvhsi::drivers
