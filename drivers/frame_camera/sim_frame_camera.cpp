// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/sim_frame_camera.h"

#include <algorithm>

#include "drivers/simulation/disturbances.h"

namespace mvhsi::drivers {

using simulation::Fault;
using simulation::fromMs;
using simulation::fromSeconds;
using simulation::toSeconds;
using Code = absl::StatusCode;

namespace {
std::string_view triggerName(TriggerMode m) {
  switch (m) {
    case TriggerMode::Software:
      return "software";
    case TriggerMode::Hardware:
      return "hardware";
    case TriggerMode::FreeRun:
      return "free_run";
  }
  return "?";
}
}  // namespace

SimFrameCamera::SimFrameCamera(SimFrameCameraConfig config, simulation::SimWorld& world, Clock& clock)
    : SimDevice(config, DeviceKind::FrameCamera, world, clock, /*frames=*/true), config_(std::move(config)) {
  settings_ = config_.initial;
  // FrameSettings defaults to 16 bits; a 12-bit sensor starts at its native depth.
  settings_.bit_depth = std::min(settings_.bit_depth, config_.native_bit_depth);
  registerProperties();
  simulation::registerDisturbanceProperties(properties(), world);
}

Status SimFrameCamera::doOpen(std::stop_token) {
  std::lock_guard lock(mutex_);
  auto checked = validate(settings_);
  if (!checked.ok()) return annotate(checked.status(), who() + ": initial settings");
  settings_ = *checked;
  acquiring_ = false;
  pending_triggers_.clear();
  return OkStatus();
}

void SimFrameCamera::doClose() noexcept {
  std::lock_guard lock(mutex_);
  acquiring_ = false;
  pending_triggers_.clear();
}

StatusOr<FrameSettings> SimFrameCamera::validate(const FrameSettings& in) const {
  FrameSettings s = in;
  if (!(s.exposure_s >= config_.min_exposure_s && s.exposure_s <= config_.max_exposure_s))
    return errorf(Code::kOutOfRange, "exposure {} s outside the camera's range [{}, {}] s", s.exposure_s,
                  config_.min_exposure_s, config_.max_exposure_s);
  if (!(s.gain >= 1.0 && s.gain <= config_.max_gain))
    return errorf(Code::kOutOfRange, "gain {} outside [1, {}]", s.gain, config_.max_gain);
  if (s.binning != 1 && s.binning != 2 && s.binning != 4 && s.binning != 8)
    return errorf(Code::kInvalidArgument, "binning {} not supported (use 1, 2, 4 or 8)", s.binning);
  if (s.bit_depth != 12 && s.bit_depth != 16)
    return errorf(Code::kInvalidArgument, "bit depth {} not supported (use 12 or 16)", s.bit_depth);
  if (s.bit_depth > config_.native_bit_depth)
    return errorf(Code::kOutOfRange, "bit depth {} exceeds the sensor's {} bits", s.bit_depth,
                  config_.native_bit_depth);
  const cv::Rect sensor(0, 0, config_.sensor.width, config_.sensor.height);
  if (!s.roi.empty()) {
    if ((s.roi & sensor) != s.roi)
      return errorf(Code::kOutOfRange, "ROI {}x{}+{}+{} lies outside the {}x{} sensor", s.roi.width,
                    s.roi.height, s.roi.x, s.roi.y, sensor.width, sensor.height);
    // The hardware reads whole superpixels: shrink the ROI to a multiple of the binning.
    s.roi.width -= s.roi.width % s.binning;
    s.roi.height -= s.roi.height % s.binning;
    if (s.roi.empty())
      return errorf(Code::kInvalidArgument, "ROI smaller than one {}x{} binned pixel", s.binning, s.binning);
    if (s.roi == sensor) s.roi = cv::Rect();
  }
  return s;
}

StatusOr<FrameSettings> SimFrameCamera::configure(const FrameSettings& settings) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard lock(mutex_);
  if (acquiring_)
    return error(Code::kFailedPrecondition, "cannot change settings while acquiring (stop first)");
  MVHSI_ASSIGN_OR_RETURN(FrameSettings s, validate(settings));
  settings_ = s;
  return s;
}

FrameSettings SimFrameCamera::settings() const {
  std::lock_guard lock(mutex_);
  return settings_;
}

Clock::Duration SimFrameCamera::readoutTime(const FrameSettings& s) const {
  if (zeroLatency()) return Clock::Duration::zero();
  // Readout time scales with the rows shifted out; binning shifts `binning` rows at once.
  const int rows = s.roi.empty() ? config_.sensor.height : s.roi.height;
  const double fraction = double(rows) / config_.sensor.height / std::max(1, s.binning);
  return fromMs(config_.readout_ms * fraction);
}

Status SimFrameCamera::startAcquisition(int buffer_count) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  if (buffer_count < 1)
    return errorf(Code::kInvalidArgument, "buffer count must be ≥ 1, got {}", buffer_count);
  std::lock_guard lock(mutex_);
  if (acquiring_) return error(Code::kFailedPrecondition, "acquisition already running");
  acquiring_ = true;
  next_index_ = 0;
  pending_triggers_.clear();
  acquisition_start_ = clock_.now();
  buffer_count_ = buffer_count;
  edges_seen_ = world_.risingEdges(config_.trigger_input_line);
  setState(DeviceState::Busy);
  return OkStatus();
}

Status SimFrameCamera::trigger() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard lock(mutex_);
  if (!acquiring_) return error(Code::kFailedPrecondition, "trigger without a running acquisition");
  if (settings_.trigger != TriggerMode::Software)
    return errorf(Code::kFailedPrecondition, "software trigger while in {} trigger mode",
                  triggerName(settings_.trigger));
  pending_triggers_.push_back(beginExposure(clock_.now()));
  return OkStatus();
}

SimFrameCamera::Exposure SimFrameCamera::beginExposure(Clock::TimePoint start) {
  world_.raiseEdge(config_.exposure_output_line, true);
  return Exposure{.start = start,
                  .wall_start = clock_.wallNow() -
                                std::chrono::duration_cast<Clock::WallTime::duration>(clock_.now() - start),
                  .path = world_.opticalPath(),
                  .target = world_.target(),
                  .scene_time_s = world_.sceneTimeS()};
}

StatusOr<Frame> SimFrameCamera::waitFrame(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  const Clock::TimePoint deadline = clock_.now() + timeout;
  FrameSettings s;
  std::optional<Exposure> exposure_info;
  std::optional<uint64_t> free_run_index;
  Clock::TimePoint start{};
  bool have_start = false;
  {
    std::lock_guard lock(mutex_);
    if (!acquiring_) return error(Code::kFailedPrecondition, "waitFrame without a running acquisition");
    s = settings_;
    if (s.trigger == TriggerMode::Software && !pending_triggers_.empty()) {
      exposure_info = pending_triggers_.front();
      pending_triggers_.pop_front();
      start = exposure_info->start;
      have_start = true;
    } else if (s.trigger == TriggerMode::FreeRun) {
      // The sensor runs on its own: frame k starts at k × period (exposure overlaps the previous readout)
      // and waits in one of buffer_count buffers; when the client falls behind, the oldest are lost and
      // the index jumps.
      const Clock::Duration exposure = latency(fromSeconds(s.exposure_s));
      const Clock::Duration period = std::max(exposure, readoutTime(s));
      uint64_t k = next_index_;
      if (period > Clock::Duration::zero()) {
        const auto since = clock_.now() - acquisition_start_ - exposure - readoutTime(s);
        if (since >= Clock::Duration::zero()) {
          const uint64_t latest = uint64_t(since / period);
          if (latest + 1 > k + uint64_t(buffer_count_)) k = latest + 1 - uint64_t(buffer_count_);
        }
      }
      start = acquisition_start_ + period * int64_t(k);
      next_index_ = k + 1;
      free_run_index = k;
      have_start = true;
    }
  }
  if (!have_start && s.trigger == TriggerMode::Hardware) {
    // Wait for the next rising edge on the trigger input; 1 ms polling on the rig clock.
    for (;;) {
      const uint64_t seen = [&] {
        std::lock_guard lock(mutex_);
        return edges_seen_;
      }();
      if (world_.risingEdges(config_.trigger_input_line) > seen) {
        std::lock_guard lock(mutex_);
        ++edges_seen_;
        start = *world_.risingEdgeTime(config_.trigger_input_line, edges_seen_);
        have_start = true;
        break;
      }
      if (clock_.now() >= deadline) break;
      MVHSI_RETURN_IF_ERROR(waitUntil(std::min(deadline, clock_.now() + std::chrono::milliseconds(1)), cancel,
                                      "waiting for a hardware trigger"));
    }
  }
  if (!have_start) {
    MVHSI_RETURN_IF_ERROR(waitUntil(deadline, cancel, "waiting for a frame"));
    return errorf(Code::kDeadlineExceeded, "no frame within {:.3f} s: no trigger arrived ({} trigger mode)",
                  toSeconds(timeout), triggerName(s.trigger));
  }

  const uint64_t index = free_run_index ? *free_run_index : [&] {
    std::lock_guard lock(mutex_);
    return next_index_++;
  }();
  const Fault fault = faults().next();
  if (fault == Fault::Disconnect) {
    {
      std::lock_guard lock(mutex_);
      acquiring_ = false;
      pending_triggers_.clear();
    }
    return disconnect(fmt::format("camera vanished during frame {} (simulated disconnect)", index));
  }
  if (fault == Fault::Timeout) {
    MVHSI_RETURN_IF_ERROR(waitUntil(deadline, cancel, "waiting for a frame"));
    return errorf(Code::kDeadlineExceeded, "frame {} did not arrive within {:.3f} s (simulated timeout)",
                  index, toSeconds(timeout));
  }

  // The light that reaches the sensor when the exposure starts (an unsettled filter gives the old band).
  if (!exposure_info) {
    MVHSI_RETURN_IF_ERROR(waitUntil(start, cancel, "exposure"));
    exposure_info = beginExposure(start);
  }
  const Clock::Duration exposure = latency(fromSeconds(s.exposure_s));
  const Clock::TimePoint ready = start + exposure + readoutTime(s);
  if (ready > deadline) {
    MVHSI_RETURN_IF_ERROR(waitUntil(deadline, cancel, "exposure"));
    return errorf(Code::kDeadlineExceeded,
                  "frame {} needs {:.3f} s (exposure + readout) but the timeout is {:.3f} s", index,
                  toSeconds(ready - start), toSeconds(timeout));
  }
  MVHSI_RETURN_IF_ERROR(waitUntil(start + exposure, cancel, "exposure"));
  world_.raiseEdge(config_.exposure_output_line, false);
  MVHSI_RETURN_IF_ERROR(waitUntil(ready, cancel, "readout"));

  simulation::SpectralRequest request{.path = exposure_info->path,
                                      .settings = s,
                                      .sensor = config_.sensor,
                                      .target = exposure_info->target,
                                      .scene_time_s = exposure_info->scene_time_s,
                                      .seed = world_.nextSeed()};
  auto pixels = world_.renderSpectral(request);
  if (!pixels.ok()) return annotate(pixels.status(), who() + ": rendering frame");
  const cv::Size expected = s.roi.empty() ? config_.sensor : s.roi.size();
  if (pixels->type() != CV_16UC1 || pixels->cols != expected.width / s.binning ||
      pixels->rows != expected.height / s.binning)
    return errorf(Code::kInternal, "renderer returned a {}x{} frame of type {}, expected {}x{} CV_16UC1",
                  pixels->cols, pixels->rows, pixels->type(), expected.width / s.binning,
                  expected.height / s.binning);
  if (fault == Fault::BadFrame)
    return errorf(Code::kDataLoss, "frame {} arrived corrupt (simulated bad transfer); retry the frame",
                  index);
  Frame frame;
  frame.pixels = std::move(*pixels);
  frame.bit_depth = s.bit_depth;
  frame.index = index;
  frame.exposure_s = s.exposure_s;
  frame.timestamp = exposure_info->wall_start;
  frame.sensor_temperature_c = config_.sensor_temperature_c;
  return frame;
}

Status SimFrameCamera::stopAcquisition() {
  std::lock_guard lock(mutex_);
  acquiring_ = false;
  pending_triggers_.clear();
  if (state() == DeviceState::Busy) setState(DeviceState::Ready);
  return OkStatus();
}

Status SimFrameCamera::setSetting(const std::function<void(FrameSettings&)>& change) {
  FrameSettings s = settings();
  change(s);
  if (state() == DeviceState::Closed) {  // remembered and validated at open()
    auto checked = validate(s);
    if (!checked.ok()) return checked.status();
    std::lock_guard lock(mutex_);
    settings_ = *checked;
    return OkStatus();
  }
  return configure(s).status();
}

void SimFrameCamera::registerProperties() {
  PropertySet& p = properties();
  p.add(
      {.name = "exposure_s",
       .type = PropertyType::Double,
       .unit = "s",
       .description = "exposure time",
       .min = config_.min_exposure_s,
       .max = config_.max_exposure_s},
      [this] { return PropertyValue(settings().exposure_s); },
      [this](const PropertyValue& v) {
        return setSetting([&](FrameSettings& s) { s.exposure_s = std::get<double>(v); });
      });
  p.add(
      {.name = "gain",
       .type = PropertyType::Double,
       .description = "analogue gain (linear)",
       .min = 1.0,
       .max = config_.max_gain},
      [this] { return PropertyValue(settings().gain); },
      [this](const PropertyValue& v) {
        return setSetting([&](FrameSettings& s) { s.gain = std::get<double>(v); });
      });
  p.add(
      {.name = "binning",
       .type = PropertyType::Int,
       .description = "square binning: 1, 2, 4 or 8",
       .min = 1.0,
       .max = 8.0},
      [this] { return PropertyValue(int64_t(settings().binning)); },
      [this](const PropertyValue& v) {
        return setSetting([&](FrameSettings& s) { s.binning = int(std::get<int64_t>(v)); });
      });
  p.add(
      {.name = "bit_depth",
       .type = PropertyType::Int,
       .unit = "bit",
       .description = "significant bits per pixel: 12 or 16",
       .min = 12.0,
       .max = 16.0},
      [this] { return PropertyValue(int64_t(settings().bit_depth)); },
      [this](const PropertyValue& v) {
        return setSetting([&](FrameSettings& s) { s.bit_depth = int(std::get<int64_t>(v)); });
      });
  p.add(
      {.name = "trigger_mode",
       .type = PropertyType::String,
       .description = "frame start",
       .allowed_values = {"software", "hardware", "free_run"}},
      [this] { return PropertyValue(std::string(triggerName(settings().trigger))); },
      [this](const PropertyValue& v) {
        const std::string& m = std::get<std::string>(v);
        return setSetting([&](FrameSettings& s) {
          s.trigger = m == "hardware"   ? TriggerMode::Hardware
                      : m == "free_run" ? TriggerMode::FreeRun
                                        : TriggerMode::Software;
        });
      });
  const char* roi_names[4] = {"roi_x", "roi_y", "roi_width", "roi_height"};
  for (int i = 0; i < 4; ++i) {
    p.add(
        {.name = roi_names[i],
         .type = PropertyType::Int,
         .unit = "px",
         .description = "region of interest in unbinned sensor pixels (0 width/height = full sensor)",
         .min = 0.0,
         .max = double(i % 2 == 0 ? config_.sensor.width : config_.sensor.height)},
        [this, i] {
          const cv::Rect r = settings().roi;
          const int vals[4] = {r.x, r.y, r.width, r.height};
          return PropertyValue(int64_t(vals[i]));
        },
        [this, i](const PropertyValue& v) {
          return setSetting([&](FrameSettings& s) {
            int* vals[4] = {&s.roi.x, &s.roi.y, &s.roi.width, &s.roi.height};
            *vals[i] = int(std::get<int64_t>(v));
          });
        });
  }
  p.add({.name = "sensor_width", .type = PropertyType::Int, .unit = "px", .description = "sensor width"},
        [this] { return PropertyValue(int64_t(config_.sensor.width)); });
  p.add({.name = "sensor_height", .type = PropertyType::Int, .unit = "px", .description = "sensor height"},
        [this] { return PropertyValue(int64_t(config_.sensor.height)); });
  p.add({.name = "sensor_temperature_c",
         .type = PropertyType::Double,
         .unit = "°C",
         .description = "sensor temperature"},
        [this] { return PropertyValue(config_.sensor_temperature_c); });
}

}  // namespace mvhsi::drivers
