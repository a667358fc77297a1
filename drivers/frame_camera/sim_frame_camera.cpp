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
  if (!s.trigger_line.empty() && s.trigger_line != config_.trigger_input_line)
    return errorf(Code::kInvalidArgument, "no trigger input '{}' (the camera's is '{}')", s.trigger_line,
                  config_.trigger_input_line);
  if (s.trigger_activation != TriggerActivation::RisingEdge)
    return errorf(Code::kInvalidArgument,
                  "trigger activation {} not supported (the camera starts on rising_edge)",
                  toString(s.trigger_activation));
  if (!(s.trigger_delay_s >= 0 && s.trigger_delay_s <= kMaxTriggerDelayS))
    return errorf(Code::kOutOfRange, "trigger delay {} s outside [0, {}] s", s.trigger_delay_s,
                  kMaxTriggerDelayS);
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
  stream_ = StreamStatistics{};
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
                  toString(settings_.trigger));
  pending_triggers_.push_back(beginExposure(clock_.now()));
  return OkStatus();
}

FrameCameraCapabilities SimFrameCamera::capabilities() const {
  FrameCameraCapabilities c;
  c.trigger_modes = {TriggerMode::Software, TriggerMode::Hardware, TriggerMode::FreeRun};
  c.trigger_lines = {config_.trigger_input_line};
  c.trigger_activations = {TriggerActivation::RisingEdge};
  c.bit_depths = config_.native_bit_depth == 16 ? std::vector<int>{12, 16} : std::vector<int>{12};
  c.binning = {1, 2, 4, 8};
  c.pixel_formats = {PixelFormat::Mono16};
  c.min_exposure_s = config_.min_exposure_s;
  c.max_exposure_s = config_.max_exposure_s;
  c.max_gain = config_.max_gain;
  c.max_trigger_delay_s = kMaxTriggerDelayS;
  c.exposure_end = true;
  return c;
}

Status SimFrameCamera::waitExposureEnd(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  Clock::TimePoint end;
  {
    std::lock_guard lock(mutex_);
    if (pending_triggers_.empty())
      return error(Code::kFailedPrecondition, "no triggered exposure to wait for");
    end = pending_triggers_.front().start + latency(fromSeconds(settings_.exposure_s));
  }
  return waitSettledWithin(end, timeout, std::move(cancel), "exposure", "exposure still running");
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

// Software trigger: the oldest pending exposure; free run: the frame the sensor's own rhythm gives next.
// mutex_ held.
std::optional<SimFrameCamera::Start> SimFrameCamera::scheduledStart(const FrameSettings& s) {
  if (s.trigger == TriggerMode::Software && !pending_triggers_.empty()) {
    Start st{.at = pending_triggers_.front().start, .exposure = pending_triggers_.front()};
    pending_triggers_.pop_front();
    st.index = next_index_++;
    return st;
  }
  if (s.trigger != TriggerMode::FreeRun) return std::nullopt;
  // The sensor runs on its own: frame k starts at k × period (exposure overlaps the previous readout) and
  // waits in one of buffer_count buffers; when the client falls behind, the oldest are lost and the index
  // jumps.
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
  stream_.lost_frames += k - next_index_;
  next_index_ = k + 1;
  return Start{.at = acquisition_start_ + period * int64_t(k), .index = k};
}

// The next rising edge on the trigger input (plus the trigger delay); 1 ms polling on the rig clock.
StatusOr<std::optional<Clock::TimePoint>> SimFrameCamera::waitTriggerEdge(const FrameSettings& s,
                                                                          Clock::TimePoint deadline,
                                                                          std::stop_token cancel) {
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (world_.risingEdges(config_.trigger_input_line) > edges_seen_) {
        ++edges_seen_;
        return std::optional(*world_.risingEdgeTime(config_.trigger_input_line, edges_seen_) +
                             latency(fromSeconds(s.trigger_delay_s)));
      }
    }
    if (clock_.now() >= deadline) return std::optional<Clock::TimePoint>();
    MVHSI_RETURN_IF_ERROR(waitUntil(std::min(deadline, clock_.now() + std::chrono::milliseconds(1)), cancel,
                                    "waiting for a hardware trigger"));
  }
}

StatusOr<Frame> SimFrameCamera::waitFrame(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  const Clock::TimePoint deadline = clock_.now() + timeout;
  FrameSettings s;
  std::optional<Start> start;
  {
    std::lock_guard lock(mutex_);
    if (!acquiring_) return error(Code::kFailedPrecondition, "waitFrame without a running acquisition");
    s = settings_;
    start = scheduledStart(s);
  }
  if (!start && s.trigger == TriggerMode::Hardware) {
    MVHSI_ASSIGN_OR_RETURN(std::optional<Clock::TimePoint> edge, waitTriggerEdge(s, deadline, cancel));
    if (edge) {
      std::lock_guard lock(mutex_);
      start = Start{.at = *edge, .index = next_index_++};
    }
  }
  if (!start) {
    MVHSI_RETURN_IF_ERROR(waitUntil(deadline, cancel, "waiting for a frame"));
    return errorf(Code::kDeadlineExceeded, "no frame within {:.3f} s: no trigger arrived ({} trigger mode)",
                  toSeconds(timeout), toString(s.trigger));
  }
  const Fault fault = nextFault();
  if (fault == Fault::Disconnect) {
    {
      std::lock_guard lock(mutex_);
      acquiring_ = false;
      pending_triggers_.clear();
    }
    return disconnect(fmt::format("camera vanished during frame {} (simulated disconnect)", start->index));
  }
  if (fault == Fault::Timeout) {
    MVHSI_RETURN_IF_ERROR(waitUntil(deadline, cancel, "waiting for a frame"));
    return errorf(Code::kDeadlineExceeded, "frame {} did not arrive within {:.3f} s (simulated timeout)",
                  start->index, toSeconds(timeout));
  }
  // The light that reaches the sensor when the exposure starts (an unsettled filter gives the old band).
  if (!start->exposure) {
    MVHSI_RETURN_IF_ERROR(waitUntil(start->at, cancel, "exposure"));
    start->exposure = beginExposure(start->at);
  }
  const Clock::Duration exposure = latency(fromSeconds(s.exposure_s));
  const Clock::TimePoint ready = start->at + exposure + readoutTime(s);
  if (ready > deadline) {
    MVHSI_RETURN_IF_ERROR(waitUntil(deadline, cancel, "exposure"));
    return errorf(Code::kDeadlineExceeded,
                  "frame {} needs {:.3f} s (exposure + readout) but the timeout is {:.3f} s", start->index,
                  toSeconds(ready - start->at), toSeconds(timeout));
  }
  MVHSI_RETURN_IF_ERROR(waitUntil(start->at + exposure, cancel, "exposure"));
  world_.raiseEdge(config_.exposure_output_line, false);
  // Rendered while the read-out time runs, as a real sensor's frame forms during its read-out: the
  // simulation's host work then hides behind the read-out instead of adding to a wall-clock sweep.
  StatusOr<cv::Mat> pixels = render(s, *start);
  MVHSI_RETURN_IF_ERROR(waitUntil(ready, cancel, "readout"));
  if (!pixels.ok()) return pixels.status();
  return readOut(s, *start, std::move(*pixels), fault == Fault::BadFrame);
}

// The picture the renderer makes of what the sensor saw during the exposure that `start` began.
StatusOr<cv::Mat> SimFrameCamera::render(const FrameSettings& s, const Start& start) {
  simulation::SpectralRequest request{.path = start.exposure->path,
                                      .settings = s,
                                      .sensor = config_.sensor,
                                      .target = start.exposure->target,
                                      .scene_time_s = start.exposure->scene_time_s,
                                      .seed = world_.nextSeed()};
  auto pixels = world_.renderSpectral(request);
  if (!pixels.ok()) return annotate(pixels.status(), who() + ": rendering frame");
  return std::move(*pixels);
}

// The frame read out of `pixels`; DataLoss for a (simulated) corrupt transfer.
StatusOr<Frame> SimFrameCamera::readOut(const FrameSettings& s, const Start& start, cv::Mat pixels,
                                        bool corrupt) {
  const cv::Size expected = s.roi.empty() ? config_.sensor : s.roi.size();
  if (pixels.type() != CV_16UC1 || pixels.cols != expected.width / s.binning ||
      pixels.rows != expected.height / s.binning)
    return errorf(Code::kInternal, "renderer returned a {}x{} frame of type {}, expected {}x{} CV_16UC1",
                  pixels.cols, pixels.rows, pixels.type(), expected.width / s.binning,
                  expected.height / s.binning);
  std::lock_guard lock(mutex_);
  if (corrupt) {
    ++stream_.failed_frames;
    return errorf(Code::kDataLoss, "frame {} arrived corrupt (simulated bad transfer); retry the frame",
                  start.index);
  }
  ++stream_.completed_frames;
  Frame frame;
  frame.pixels = std::move(pixels);
  frame.bit_depth = s.bit_depth;
  frame.index = start.index;
  frame.exposure_s = s.exposure_s;
  frame.timestamp = start.exposure->wall_start;
  frame.timestamp_source = TimestampSource::Device;  // the start of exposure, exactly
  frame.sensor_temperature_c = config_.sensor_temperature_c;
  frame.stream = stream_;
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
      [this] { return PropertyValue(std::string(toString(settings().trigger))); },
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
