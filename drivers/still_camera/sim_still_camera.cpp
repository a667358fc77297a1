// SPDX-License-Identifier: Apache-2.0
#include "drivers/still_camera/sim_still_camera.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace mvhsi::drivers {

using simulation::Fault;
using simulation::fromMs;
using simulation::fromSeconds;
using Code = absl::StatusCode;

namespace {
// The K-x's nominal 1/3-stop shutter times (s) and the DA L 18-55's f-numbers; ISO in full stops.
constexpr double kShutterStops[] = {
    1 / 6000.0, 1 / 5000.0, 1 / 4000.0, 1 / 3200.0, 1 / 2500.0, 1 / 2000.0, 1 / 1600.0, 1 / 1250.0,
    1 / 1000.0, 1 / 800.0,  1 / 640.0,  1 / 500.0,  1 / 400.0,  1 / 320.0,  1 / 250.0,  1 / 200.0,
    1 / 160.0,  1 / 125.0,  1 / 100.0,  1 / 80.0,   1 / 60.0,   1 / 50.0,   1 / 40.0,   1 / 30.0,
    1 / 25.0,   1 / 20.0,   1 / 15.0,   1 / 13.0,   1 / 10.0,   1 / 8.0,    1 / 6.0,    1 / 5.0,
    1 / 4.0,    0.3,        0.4,        0.5,        0.6,        0.8,        1.0,        1.3,
    1.6,        2.0,        2.5,        3.2,        4.0,        5.0,        6.0,        8.0,
    10.0,       13.0,       15.0,       20.0,       25.0,       30.0};
constexpr double kApertureStops[] = {3.5,  4.0,  4.5,  5.0,  5.6,  6.3,  7.1,  8.0, 9.0,
                                     10.0, 11.0, 13.0, 14.0, 16.0, 18.0, 20.0, 22.0};
constexpr double kIsoStops[] = {100, 200, 400, 800, 1600, 3200, 6400};

// Nearest stop in photographic (logarithmic) terms.
template <size_t N>
double snapTo(const double (&stops)[N], double value) {
  double best = stops[0];
  for (double s : stops)
    if (std::abs(std::log(s / value)) < std::abs(std::log(best / value))) best = s;
  return best;
}
}  // namespace

SimStillCamera::SimStillCamera(SimStillCameraConfig config, simulation::SimWorld& world, Clock& clock)
    : SimDevice(config, DeviceKind::StillCamera, world, clock, /*frames=*/true), config_(std::move(config)) {
  settings_ = config_.initial;
  registerProperties();
}

Status SimStillCamera::doOpen(std::stop_token) {
  std::lock_guard lock(mutex_);
  pending_.reset();  // a picture left in a camera that was gone is lost with it
  auto s = snap(settings_);
  if (!s.ok()) return annotate(s.status(), who() + ": initial settings");
  settings_ = *s;
  return OkStatus();
}

StatusOr<StillSettings> SimStillCamera::snap(const StillSettings& in) const {
  StillSettings s = in;
  if (s.iso < kMinIso || s.iso > kMaxIso)
    return errorf(Code::kOutOfRange, "ISO {} outside [{}, {}]", s.iso, kMinIso, kMaxIso);
  if (!(s.shutter_s >= kMinShutterS * 0.99 && s.shutter_s <= kMaxShutterS))
    return errorf(Code::kOutOfRange, "shutter {} s outside [1/6000, 30] s", s.shutter_s);
  if (!(s.aperture_f >= kMinAperture * 0.99 && s.aperture_f <= kMaxAperture * 1.01))
    return errorf(Code::kOutOfRange, "aperture f/{} outside [f/{}, f/{}]", s.aperture_f, kMinAperture,
                  kMaxAperture);
  s.iso = int(snapTo(kIsoStops, s.iso));
  s.shutter_s = snapTo(kShutterStops, s.shutter_s);
  s.aperture_f = snapTo(kApertureStops, s.aperture_f);
  return s;
}

StatusOr<StillSettings> SimStillCamera::configure(const StillSettings& settings) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_ASSIGN_OR_RETURN(StillSettings s, snap(settings));
  std::lock_guard lock(mutex_);
  settings_ = s;
  return s;
}

StillSettings SimStillCamera::settings() const {
  std::lock_guard lock(mutex_);
  return settings_;
}

Status SimStillCamera::expose(std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  {
    std::lock_guard lock(mutex_);
    if (pending_)
      return error(Code::kFailedPrecondition, "the last picture was not downloaded yet (download it first)");
  }
  const StillSettings s = settings();
  MVHSI_RETURN_IF_ERROR(waitFor(latencyMs(config_.shutter_lag_ms), cancel, "capture"));
  const Fault fault = nextFault();
  if (fault == Fault::Disconnect) return disconnect("camera vanished during capture (simulated disconnect)");
  if (fault == Fault::Timeout) {
    MVHSI_RETURN_IF_ERROR(waitFor(latencyMs(config_.timeout_ms), cancel, "capture"));
    return errorf(Code::kDeadlineExceeded, "no picture within {:.1f} s of the shutter (simulated timeout)",
                  config_.timeout_ms / 1000.0);
  }
  setState(DeviceState::Busy);
  // The shutter is open now: the picture is finished even if cancel is requested (a DSLR cannot stop).
  {
    std::lock_guard lock(mutex_);
    pending_ = Picture{
        .request = {.settings = s,
                    .size = config_.image_size,
                    .target = world_.target(),
                    .scene_time_s = world_.sceneTimeS(),
                    .seed = world_.nextSeed()},
        .captured_at = clock_.wallNow(),
        .transferred_at = clock_.now() + latency(fromSeconds(s.shutter_s) + fromMs(config_.transfer_ms)),
        .corrupt = fault == Fault::BadFrame};
  }
  if (!zeroLatency()) clock_.sleepFor(fromSeconds(s.shutter_s));
  return OkStatus();
}

std::optional<Clock::TimePoint> SimStillCamera::pictureReadyAt() const {
  std::lock_guard lock(mutex_);
  if (!pending_) return std::nullopt;
  return pending_->transferred_at;
}

StatusOr<StillImage> SimStillCamera::download() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::optional<Picture> picture;
  {
    std::lock_guard lock(mutex_);
    picture = std::move(pending_);
    pending_.reset();
  }
  if (!picture) return error(Code::kFailedPrecondition, "no picture to download (expose first)");
  // Rendered while the transfer time runs, so that the simulation's host work hides behind the transfer a
  // real camera spends anyway instead of lengthening a wall-clock capture.
  auto rgb = world_.renderStill(picture->request);
  if (picture->transferred_at > clock_.now()) clock_.sleepUntil(picture->transferred_at);
  setState(DeviceState::Ready);
  if (!rgb.ok()) return annotate(rgb.status(), who() + ": rendering the picture");
  if ((rgb->type() != CV_8UC3 && rgb->type() != CV_16UC3) || rgb->size() != config_.image_size)
    return errorf(Code::kInternal, "renderer returned a {}x{} image of type {}, expected {}x{} RGB",
                  rgb->cols, rgb->rows, rgb->type(), config_.image_size.width, config_.image_size.height);
  if (picture->corrupt)
    return error(Code::kDataLoss, "downloaded picture is corrupt (simulated bad transfer); shoot again");
  return develop(std::move(*rgb), picture->request.settings, picture->captured_at);
}

// The camera's file: the picture at the configured depth, its Bayer mosaic when raw, and the EXIF-like tags.
StillImage SimStillCamera::develop(cv::Mat rgb, const StillSettings& s, Clock::WallTime captured_at) {
  StillImage image;
  const bool in16 = rgb.depth() == CV_16U;
  if (config_.bit_depth == 16 && !in16)
    rgb.convertTo(image.rgb, CV_16UC3, 257.0);
  else if (config_.bit_depth == 8 && in16)
    rgb.convertTo(image.rgb, CV_8UC3, 1.0 / 257.0);
  else
    image.rgb = std::move(rgb);
  image.bit_depth = config_.bit_depth;
  if (s.raw) {
    // Mosaic the picture into the Bayer pattern the sensor would have recorded (16-bit, 12 significant).
    cv::Mat raw(image.rgb.size(), CV_16UC1);
    const double to12 = image.rgb.depth() == CV_16U ? 4095.0 / 65535.0 : 4095.0 / 255.0;
    // RGGB: (0,0)=R, (0,1)=G, (1,0)=G, (1,1)=B; channels in memory are B,G,R.
    for (int y = 0; y < raw.rows; ++y) {
      auto* out = raw.ptr<uint16_t>(y);
      for (int x = 0; x < raw.cols; ++x) {
        const int ch = (y % 2 == 0) ? (x % 2 == 0 ? 2 : 1) : (x % 2 == 0 ? 1 : 0);
        const double v = image.rgb.depth() == CV_16U ? image.rgb.at<cv::Vec3w>(y, x)[ch]
                                                     : image.rgb.at<cv::Vec3b>(y, x)[ch];
        out[x] = uint16_t(std::lround(v * to12));
      }
    }
    image.raw = raw;
    image.bayer_pattern = config_.bayer_pattern;
  }
  image.settings = s;
  image.captured_at = captured_at;
  std::lock_guard lock(mutex_);
  image.metadata = {{"camera_model", config_.model},
                    {"camera_serial", config_.serial},
                    {"lens", "smc PENTAX-DA L 18-55mm F3.5-5.6 AL (simulated)"},
                    {"focal_length_mm", "18"},
                    {"shot", std::to_string(++shots_)}};
  return image;
}

StatusOr<cv::Mat> SimStillCamera::liveViewFrame(int max_side) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  if (max_side < 16) return errorf(Code::kInvalidArgument, "live view size {} too small (≥ 16)", max_side);
  const double scale =
      std::min(1.0, double(max_side) / std::max(config_.image_size.width, config_.image_size.height));
  const cv::Size size(std::max(16, int(config_.image_size.width * scale)),
                      std::max(16, int(config_.image_size.height * scale)));
  spendMs(config_.live_view_ms);
  simulation::StillRequest request{.settings = settings(),
                                   .size = size,
                                   .target = world_.target(),
                                   .scene_time_s = world_.sceneTimeS(),
                                   .seed = world_.nextSeed()};
  auto rgb = world_.renderStill(request);
  if (!rgb.ok()) return annotate(rgb.status(), who() + ": rendering live view");
  if (rgb->depth() == CV_16U) rgb->convertTo(*rgb, CV_8UC3, 1.0 / 257.0);
  return rgb;
}

Status SimStillCamera::setSetting(const std::function<void(StillSettings&)>& change) {
  StillSettings s = settings();
  change(s);
  if (state() == DeviceState::Closed) {
    MVHSI_ASSIGN_OR_RETURN(StillSettings snapped, snap(s));
    std::lock_guard lock(mutex_);
    settings_ = snapped;
    return OkStatus();
  }
  return configure(s).status();
}

void SimStillCamera::registerProperties() {
  PropertySet& p = properties();
  p.add(
      {.name = "iso",
       .type = PropertyType::Int,
       .description = "ISO speed (snaps to full stops)",
       .min = double(kMinIso),
       .max = double(kMaxIso)},
      [this] { return PropertyValue(int64_t(settings().iso)); },
      [this](const PropertyValue& v) {
        return setSetting([&](StillSettings& s) { s.iso = int(std::get<int64_t>(v)); });
      });
  p.add(
      {.name = "shutter_s",
       .type = PropertyType::Double,
       .unit = "s",
       .description = "shutter time (snaps to 1/3 stops)",
       .min = kMinShutterS,
       .max = kMaxShutterS},
      [this] { return PropertyValue(settings().shutter_s); },
      [this](const PropertyValue& v) {
        return setSetting([&](StillSettings& s) { s.shutter_s = std::get<double>(v); });
      });
  p.add(
      {.name = "aperture_f",
       .type = PropertyType::Double,
       .description = "f-number (snaps to 1/3 stops)",
       .min = kMinAperture,
       .max = kMaxAperture},
      [this] { return PropertyValue(settings().aperture_f); },
      [this](const PropertyValue& v) {
        return setSetting([&](StillSettings& s) { s.aperture_f = std::get<double>(v); });
      });
  p.add(
      {.name = "raw", .type = PropertyType::Bool, .description = "also record the raw Bayer mosaic"},
      [this] { return PropertyValue(settings().raw); },
      [this](const PropertyValue& v) {
        return setSetting([&](StillSettings& s) { s.raw = std::get<bool>(v); });
      });
  p.add({.name = "image_width", .type = PropertyType::Int, .unit = "px", .description = "image width"},
        [this] { return PropertyValue(int64_t(config_.image_size.width)); });
  p.add({.name = "image_height", .type = PropertyType::Int, .unit = "px", .description = "image height"},
        [this] { return PropertyValue(int64_t(config_.image_size.height)); });
  p.add({.name = "bit_depth", .type = PropertyType::Int, .unit = "bit", .description = "bits per channel"},
        [this] { return PropertyValue(int64_t(config_.bit_depth)); });
}

}  // namespace mvhsi::drivers
