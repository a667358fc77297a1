// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/v4l2_frame_camera.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>

#include "drivers/frame_camera/frame_settings_properties.h"

namespace mvhsi::drivers {

using transport::fourccName;
using transport::V4l2Dequeued;
using Code = absl::StatusCode;

namespace {
constexpr double kExposureUnitS = 100e-6;  // V4L2_CID_EXPOSURE_ABSOLUTE counts 100 µs

std::optional<MonoFormat> monoOf(uint32_t fourcc) {
  switch (fourcc) {
    case V4L2_PIX_FMT_Y16:
      return MonoFormat::Mono16;
    case V4L2_PIX_FMT_Y12:
      return MonoFormat::Mono12;
    case V4L2_PIX_FMT_GREY:
      return MonoFormat::Mono8;
    case V4L2_PIX_FMT_YUYV:
      return MonoFormat::Yuv422_8;
    default:
      return std::nullopt;
  }
}

DeviceInfo infoFor(const V4l2FrameCameraConfig& c) {
  DeviceInfo info;
  info.id = c.id;
  info.kind = DeviceKind::FrameCamera;
  info.backend = "v4l2";
  info.model = c.model;
  info.serial = c.path;
  return info;
}

std::vector<std::string> names(const std::vector<uint32_t>& fourccs) {
  std::vector<std::string> out;
  for (uint32_t f : fourccs) out.push_back(fourccName(f));
  return out;
}
}  // namespace

V4l2FrameCamera::V4l2FrameCamera(V4l2FrameCameraConfig config, Clock& clock)
    : DeviceBase(infoFor(config)), config_(std::move(config)), clock_(clock) {
  settings_ = config_.initial;
  limits_.sensor = config_.sensor;
  registerProperties();
}

cv::Size V4l2FrameCamera::sensorSize() const {
  std::lock_guard lock(mutex_);
  return limits_.sensor;
}

FrameCameraCapabilities V4l2FrameCamera::capabilities() const {
  std::lock_guard lock(mutex_);
  FrameCameraCapabilities c;
  c.trigger_modes = {TriggerMode::FreeRun};
  c.binning = {1};
  c.bit_depths = limits_.bit_depths.empty() ? std::vector<int>{settings_.bit_depth} : limits_.bit_depths;
  for (int depth : c.bit_depths)
    c.pixel_formats.push_back(depth == 8    ? PixelFormat::Mono8
                              : depth == 12 ? PixelFormat::Mono12
                                            : PixelFormat::Mono16);
  c.min_exposure_s = double(limits_.exposure_min) * kExposureUnitS;
  c.max_exposure_s = double(limits_.exposure_max) * kExposureUnitS;
  c.max_gain =
      limits_.has_gain ? 1.0 + double(limits_.gain_max - limits_.gain_min) / config_.gain_raw_per_unit : 1.0;
  return c;
}

FrameSettings V4l2FrameCamera::settings() const {
  std::lock_guard lock(mutex_);
  return settings_;
}

V4l2Limits V4l2FrameCamera::limits() const {
  std::lock_guard lock(mutex_);
  return limits_;
}

Status V4l2FrameCamera::doOpen(std::stop_token cancel) {
  std::lock_guard lock(io_);
  if (cancel.stop_requested()) return error(Code::kAborted, "open cancelled by close()");
  buffers_.clear();
  device_.reset();
  const transport::V4l2Opener opener = config_.opener ? config_.opener : transport::linuxV4l2Opener();
  auto device = opener(config_.path);
  if (!device.ok())
    return error(device.status().code(),
                 fmt::format("{} ({}: the camera's node, e.g. /dev/video0 or a /dev/v4l/by-id/ name)",
                             messageOf(device.status()), config_.path_key));
  auto caps = (*device)->queryCapabilities();
  if (!caps.ok()) return error(caps.status().code(), messageOf(caps.status()));
  if (!caps->canCapture() || !caps->canStream())
    return errorf(Code::kFailedPrecondition,
                  "{} ({}) is not a streaming video capture node (device caps 0x{:08x}); a camera often has "
                  "a metadata node beside its capture node: `v4l2-ctl --list-devices`",
                  config_.path, caps->card, caps->device_caps);
  device_ = std::move(*device);
  auto limits = readLimits();
  if (!limits.ok()) {
    device_.reset();
    return limits.status();
  }
  auto applied = apply(*limits, settings());
  if (!applied.ok()) {
    device_.reset();
    return applied.status();
  }
  std::lock_guard state(mutex_);
  limits_ = *limits;
  settings_ = *applied;
  card_ = caps->card;
  driver_ = caps->driver;
  acquiring_ = false;
  return OkStatus();
}

void V4l2FrameCamera::doClose() noexcept {
  std::lock_guard lock(io_);
  bool acquiring = false;
  {
    std::lock_guard state(mutex_);
    acquiring = std::exchange(acquiring_, false);
  }
  if (device_ && acquiring && !device_->vanished()) {
    (void)device_->streamOff();
    (void)device_->requestBuffers(0);
  }
  buffers_.clear();
  device_.reset();
}

StatusOr<V4l2Limits> V4l2FrameCamera::readLimits() {
  V4l2Limits l;
  auto formats = device_->enumFormats();
  if (!formats.ok()) return deviceError(formats.status());
  for (const auto& f : *formats)
    if (!f.compressed && monoOf(f.fourcc)) l.fourccs.push_back(f.fourcc);
  if (l.fourccs.empty())
    return errorf(Code::kFailedPrecondition,
                  "{} offers none of the formats this backend reads (Y16, Y12, GREY, YUYV)", config_.path);
  for (uint32_t f : l.fourccs) {
    const int depth = significantBits(*monoOf(f));
    if (std::find(l.bit_depths.begin(), l.bit_depths.end(), depth) == l.bit_depths.end())
      l.bit_depths.push_back(depth);
    auto sizes = device_->enumFrameSizes(f);
    if (!sizes.ok()) return deviceError(sizes.status());
    for (const auto& s : *sizes)
      if (int64_t(s.width) * s.height > int64_t(l.sensor.area()))
        l.sensor = cv::Size(int(s.width), int(s.height));
  }
  std::sort(l.bit_depths.begin(), l.bit_depths.end());
  if (l.sensor.empty()) {
    auto current = device_->getFormat();
    if (!current.ok()) return deviceError(current.status());
    l.sensor = cv::Size(int(current->width), int(current->height));
  }
  auto exposure = device_->queryControl(V4L2_CID_EXPOSURE_ABSOLUTE);
  if (exposure.status().code() == Code::kNotFound)
    return errorf(
        Code::kFailedPrecondition,
        "{} has no absolute exposure control (V4L2_CID_EXPOSURE_ABSOLUTE), which this backend needs",
        config_.path);
  if (!exposure.ok()) return deviceError(exposure.status());
  l.exposure_min = exposure->minimum;
  l.exposure_max = exposure->maximum;
  auto gain = device_->queryControl(V4L2_CID_GAIN);
  if (gain.ok() && !gain->disabled()) {
    l.has_gain = true;
    l.gain_min = gain->minimum;
    l.gain_max = gain->maximum;
  } else if (!gain.ok() && gain.status().code() != Code::kNotFound) {
    return deviceError(gain.status());
  }
  return l;
}

StatusOr<uint32_t> V4l2FrameCamera::chooseFormat(const V4l2Limits& l, int bit_depth) const {
  auto offered = [&](uint32_t f) {
    return std::find(l.fourccs.begin(), l.fourccs.end(), f) != l.fourccs.end();
  };
  if (config_.fourcc != 0) {
    if (!offered(config_.fourcc))
      return errorf(Code::kFailedPrecondition, "{} does not offer the configured format {} (it offers: {})",
                    config_.path, fourccName(config_.fourcc), fmt::join(names(l.fourccs), ", "));
    if (significantBits(*monoOf(config_.fourcc)) != bit_depth)
      return errorf(Code::kOutOfRange, "bit depth {} does not match the configured format {} ({} bits)",
                    bit_depth, fourccName(config_.fourcc), significantBits(*monoOf(config_.fourcc)));
    return config_.fourcc;
  }
  std::vector<uint32_t> candidates;
  if (bit_depth == 16) candidates = {V4L2_PIX_FMT_Y16};
  if (bit_depth == 12) candidates = {V4L2_PIX_FMT_Y12};
  if (bit_depth == 8) candidates = {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV};
  for (uint32_t f : candidates)
    if (offered(f)) return f;
  return errorf(Code::kOutOfRange, "no {}-bit format on {} (it offers: {})", bit_depth, config_.path,
                fmt::join(names(l.fourccs), ", "));
}

StatusOr<FrameSettings> V4l2FrameCamera::apply(const V4l2Limits& l, const FrameSettings& want) {
  if (want.trigger != TriggerMode::FreeRun)
    return errorf(
        Code::kOutOfRange,
        "{} trigger mode: V4L2 has no software trigger and no standard hardware trigger, the camera "
        "free-runs (use trigger_mode free_run)",
        triggerModeName(want.trigger));
  if (want.binning != 1)
    return errorf(Code::kOutOfRange, "binning {}: V4L2 has no standard binning (use 1)", want.binning);
  const double min_s = double(l.exposure_min) * kExposureUnitS,
               max_s = double(l.exposure_max) * kExposureUnitS;
  if (!(want.exposure_s >= min_s && want.exposure_s <= max_s))
    return errorf(Code::kOutOfRange, "exposure {} s outside the camera's range [{}, {}] s", want.exposure_s,
                  min_s, max_s);
  const double max_gain =
      l.has_gain ? 1.0 + double(l.gain_max - l.gain_min) / config_.gain_raw_per_unit : 1.0;
  if (!(want.gain >= 1.0 - 1e-9 && want.gain <= max_gain + 1e-9))
    return errorf(Code::kOutOfRange, "gain {} outside [1, {}]{}", want.gain, max_gain,
                  l.has_gain ? "" : " (the camera has no gain control)");
  const cv::Rect sensor(0, 0, l.sensor.width, l.sensor.height);
  if (!want.roi.empty() && (want.roi & sensor) != want.roi)
    return errorf(Code::kOutOfRange, "ROI {}x{}+{}+{} lies outside the {}x{} frame", want.roi.width,
                  want.roi.height, want.roi.x, want.roi.y, sensor.width, sensor.height);
  MVHSI_ASSIGN_OR_RETURN(const uint32_t fourcc, chooseFormat(l, want.bit_depth));

  auto format = device_->setFormat({uint32_t(l.sensor.width), uint32_t(l.sensor.height), fourcc, 0, 0});
  if (!format.ok()) return deviceError(format.status());
  if (format->fourcc != fourcc || format->width != uint32_t(l.sensor.width) ||
      format->height != uint32_t(l.sensor.height))
    return errorf(Code::kFailedPrecondition, "{} gave {} {}x{} when asked for {} {}x{}", config_.path,
                  fourccName(format->fourcc), format->width, format->height, fourccName(fourcc),
                  l.sensor.width, l.sensor.height);
  if (device_->queryControl(V4L2_CID_EXPOSURE_AUTO).ok())
    if (Status st = device_->setControl(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL); !st.ok())
      return deviceError(st);
  const int64_t exposure =
      std::clamp<int64_t>(std::llround(want.exposure_s / kExposureUnitS), l.exposure_min, l.exposure_max);
  if (Status st = device_->setControl(V4L2_CID_EXPOSURE_ABSOLUTE, exposure); !st.ok()) return deviceError(st);
  auto exposure_read = device_->getControl(V4L2_CID_EXPOSURE_ABSOLUTE);
  if (!exposure_read.ok()) return deviceError(exposure_read.status());
  FrameSettings applied = want;
  applied.exposure_s = double(*exposure_read) * kExposureUnitS;
  if (l.has_gain) {
    const int64_t raw = l.gain_min + std::llround((want.gain - 1.0) * config_.gain_raw_per_unit);
    if (Status st = device_->setControl(V4L2_CID_GAIN, raw); !st.ok()) return deviceError(st);
    auto gain_read = device_->getControl(V4L2_CID_GAIN);
    if (!gain_read.ok()) return deviceError(gain_read.status());
    applied.gain = 1.0 + double(*gain_read - l.gain_min) / config_.gain_raw_per_unit;
  }
  if (applied.roi == sensor) applied.roi = cv::Rect();
  applied.bit_depth = significantBits(*monoOf(fourcc));
  std::lock_guard state(mutex_);
  format_ = *format;
  return applied;
}

Status V4l2FrameCamera::deviceError(const Status& status) {
  if (device_ && device_->vanished()) {
    setState(DeviceState::Disconnected, "the video node vanished");
    countTransport("disconnects");
    {
      std::lock_guard state(mutex_);
      acquiring_ = false;
    }
    buffers_.clear();
    device_.reset();  // a vanished node's file descriptor closes at once
  }
  return error(status.code(), messageOf(status));
}

StatusOr<FrameSettings> V4l2FrameCamera::configure(const FrameSettings& wanted) {
  std::lock_guard lock(io_);
  MVHSI_RETURN_IF_ERROR(requireOpen());
  V4l2Limits l;
  {
    std::lock_guard state(mutex_);
    if (acquiring_)
      return error(Code::kFailedPrecondition, "cannot change settings while acquiring (stop first)");
    l = limits_;
  }
  MVHSI_ASSIGN_OR_RETURN(FrameSettings applied, apply(l, wanted));
  std::lock_guard state(mutex_);
  settings_ = applied;
  return applied;
}

Status V4l2FrameCamera::startAcquisition(int buffer_count) {
  if (buffer_count < 1)
    return errorf(Code::kInvalidArgument, "buffer count must be ≥ 1, got {}", buffer_count);
  std::lock_guard lock(io_);
  MVHSI_RETURN_IF_ERROR(requireOpen());
  {
    std::lock_guard state(mutex_);
    if (acquiring_) return error(Code::kFailedPrecondition, "acquisition already running");
  }
  auto count = device_->requestBuffers(std::max(buffer_count, config_.buffer_count));
  if (!count.ok()) return deviceError(count.status());
  if (*count < 1) return errorf(Code::kResourceExhausted, "{} allocated no buffers", config_.path);
  buffers_.clear();
  for (int i = 0; i < *count; ++i) {
    auto bytes = device_->mapBuffer(i);
    if (!bytes.ok()) return deviceError(bytes.status());
    buffers_.push_back(*bytes);
    if (Status st = device_->queueBuffer(i); !st.ok()) return deviceError(st);
  }
  if (Status st = device_->streamOn(); !st.ok()) return deviceError(st);
  std::lock_guard state(mutex_);
  acquiring_ = true;
  first_sequence_.reset();
  stream_ = {};
  setState(DeviceState::Busy);
  return OkStatus();
}

Status V4l2FrameCamera::trigger() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  return error(Code::kFailedPrecondition,
               "V4L2 has no software trigger: the camera free-runs (trigger_mode free_run)");
}

StatusOr<Frame> V4l2FrameCamera::waitFrame(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  const Clock::TimePoint deadline = clock_.now() + timeout;
  for (;;) {
    if (cancel.stop_requested()) return error(Code::kAborted, "waiting for a frame: cancelled");
    const auto left = deadline - clock_.now();
    if (left <= Clock::Duration::zero()) break;
    std::lock_guard lock(io_);
    MVHSI_RETURN_IF_ERROR(requireOpen());
    {
      std::lock_guard state(mutex_);
      if (!acquiring_) return error(Code::kFailedPrecondition, "waitFrame without a running acquisition");
    }
    auto b = device_->dequeueBuffer(std::min<std::chrono::nanoseconds>(left, config_.pop_slice));
    if (!b.ok()) {
      if (b.status().code() == Code::kDeadlineExceeded) continue;
      return deviceError(b.status());
    }
    if (b->index >= buffers_.size())
      return errorf(Code::kInternal, "driver returned unknown buffer {}", b->index);
    StatusOr<Frame> frame = toFrame(*b, buffers_[b->index]);
    if (Status st = device_->queueBuffer(int(b->index)); !st.ok()) return deviceError(st);
    return frame;
  }
  return errorf(Code::kDeadlineExceeded,
                "no frame within {:.3f} s from the free-running camera (is it streaming? "
                "`v4l2-ctl --stream-mmap` shows whether frames come)",
                std::chrono::duration<double>(timeout).count());
}

StatusOr<Frame> V4l2FrameCamera::toFrame(const V4l2Dequeued& b, std::span<const uint8_t> bytes) {
  std::lock_guard state(mutex_);
  if (!first_sequence_) {
    first_sequence_ = b.sequence;
  } else if (uint32_t(b.sequence - last_sequence_) > 1) {
    dropped_ += uint32_t(b.sequence - last_sequence_) - 1;
    stream_.lost_frames += uint32_t(b.sequence - last_sequence_) - 1;
  }
  last_sequence_ = b.sequence;
  const uint64_t index = uint32_t(b.sequence - *first_sequence_);
  if ((b.flags & V4L2_BUF_FLAG_ERROR) != 0 || b.bytes_used < format_.size_image) {
    ++damaged_;
    ++stream_.failed_frames;
    countTransport("damaged_frames");
    return errorf(Code::kDataLoss, "frame {} arrived damaged ({}, {} of {} bytes); retry the frame", index,
                  (b.flags & V4L2_BUF_FLAG_ERROR) ? "the driver flagged an error" : "short", b.bytes_used,
                  format_.size_image);
  }
  auto pixels =
      unpackMono(*monoOf(format_.fourcc), bytes.data(), std::min<size_t>(bytes.size(), b.bytes_used),
                 int(format_.width), int(format_.height), format_.bytes_per_line);
  if (!pixels.ok()) return errorf(pixels.status().code(), "frame {}: {}", index, messageOf(pixels.status()));
  ++stream_.completed_frames;
  countTransport("frames");
  Frame frame;
  frame.stream = stream_;
  frame.timestamp_source = TimestampSource::Host;  // the kernel's clock, not the camera's
  frame.pixels = settings_.roi.empty() ? std::move(*pixels) : (*pixels)(settings_.roi).clone();
  frame.bit_depth = settings_.bit_depth;
  frame.index = index;
  frame.exposure_s = settings_.exposure_s;
  // The driver's CLOCK_MONOTONIC stamp, moved onto the wall clock; it marks the end of the exposure unless
  // the driver says start of exposure (V4L2_BUF_FLAG_TSTAMP_SRC_SOE).
  Clock::WallTime stamp = clock_.wallNow();
  if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC)
    stamp -=
        std::chrono::duration_cast<Clock::WallTime::duration>(clock_.now().time_since_epoch() - b.timestamp);
  if ((b.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) != V4L2_BUF_FLAG_TSTAMP_SRC_SOE)
    stamp -= std::chrono::duration_cast<Clock::WallTime::duration>(
        std::chrono::duration<double>(settings_.exposure_s));
  frame.timestamp = stamp;
  return frame;
}

Status V4l2FrameCamera::stopAcquisition() {
  std::lock_guard lock(io_);
  bool acquiring = false;
  {
    std::lock_guard state(mutex_);
    acquiring = std::exchange(acquiring_, false);
  }
  Status result;
  if (acquiring && device_) {
    if (Status st = device_->streamOff(); !st.ok()) result = deviceError(st);
    if (device_) {
      auto freed = device_->requestBuffers(0);
      if (!freed.ok() && result.ok()) result = deviceError(freed.status());
    }
  }
  buffers_.clear();
  if (state() == DeviceState::Busy) setState(DeviceState::Ready);
  return result;
}

void V4l2FrameCamera::registerProperties() {
  PropertySet& p = properties();
  addFrameSettingsProperties(p, {.current = [this] { return settings(); },
                                 .apply = [this](const FrameSettings& s) -> Status {
                                   if (!isOpen()) {  // checked against the camera at the next open()
                                     std::lock_guard state(mutex_);
                                     settings_ = s;
                                     return OkStatus();
                                   }
                                   return configure(s).status();
                                 },
                                 .trigger_modes = {TriggerMode::FreeRun}});
  auto text = [&](const char* name, const char* description, auto getter) {
    p.add({.name = name, .type = PropertyType::String, .description = description, .read_only = true},
          [this, getter] {
            std::lock_guard state(mutex_);
            return PropertyValue(getter(*this));
          });
  };
  text("camera_card", "the camera's name (VIDIOC_QUERYCAP card)",
       [](const V4l2FrameCamera& c) { return c.card_; });
  text("camera_driver", "kernel driver", [](const V4l2FrameCamera& c) { return c.driver_; });
  text("pixel_format", "V4L2 format in use",
       [](const V4l2FrameCamera& c) { return fourccName(c.format_.fourcc); });
  auto number = [&](const char* name, const char* unit, const char* description, auto getter) {
    p.add({.name = name,
           .type = PropertyType::Double,
           .unit = unit,
           .description = description,
           .read_only = true},
          [this, getter] {
            std::lock_guard state(mutex_);
            return PropertyValue(double(getter(*this)));
          });
  };
  number("sensor_width", "px", "frame width",
         [](const V4l2FrameCamera& c) { return c.limits_.sensor.width; });
  number("sensor_height", "px", "frame height",
         [](const V4l2FrameCamera& c) { return c.limits_.sensor.height; });
  number("frames_dropped", "", "frames the driver's sequence skipped",
         [](const V4l2FrameCamera& c) { return c.dropped_; });
  number("frames_damaged", "", "frames that arrived damaged",
         [](const V4l2FrameCamera& c) { return c.damaged_; });
}

}  // namespace mvhsi::drivers
