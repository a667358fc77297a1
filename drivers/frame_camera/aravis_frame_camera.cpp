// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/aravis_frame_camera.h"

#include <fmt/format.h>

#include <future>

#include "drivers/frame_camera/frame_settings_properties.h"

namespace mvhsi::drivers {

using aravis::ReceivedBuffer;
using aravis::Stream;
using Code = absl::StatusCode;

namespace {
DeviceInfo infoFor(const AravisFrameCameraConfig& c) {
  DeviceInfo info;
  info.id = c.id;
  info.kind = DeviceKind::FrameCamera;
  info.backend = "aravis";
  info.model = c.model;
  info.serial = c.connect.camera;
  return info;
}

double seconds(std::chrono::nanoseconds d) { return std::chrono::duration<double>(d).count(); }

StreamStatistics statisticsOf(const aravis::StreamCounters& c) {
  return {.completed_frames = c.completed_buffers,
          .failed_frames = c.failures,
          .lost_frames = c.missing_frames + c.underruns,
          .missing_packets = c.missing_packets,
          .resent_packets = c.resent_packets};
}
}  // namespace

AravisFrameCamera::AravisFrameCamera(AravisFrameCameraConfig config, Clock& clock)
    : DeviceBase(infoFor(config)), config_(std::move(config)), clock_(clock) {
  settings_ = config_.initial;
  limits_.sensor = config_.sensor;
  registerProperties();
  lost_relay_->camera = this;
}

AravisFrameCamera::~AravisFrameCamera() {
  close();
  {
    std::lock_guard relay(lost_relay_->mutex);  // waits for a control-lost handler that is running
    lost_relay_->camera = nullptr;
  }
  // Releasing a dead camera's objects takes ~12 s of GVCP timeouts (docs/drivers/aravis.md); close() waited
  // close_timeout for them. The thread owns only those objects, so it finishes on its own.
  if (!teardown_.joinable()) return;
  if (released_.valid() && released_.wait_for(std::chrono::seconds(0)) != std::future_status::ready)
    teardown_.detach();
  else
    teardown_.join();
}

cv::Size AravisFrameCamera::sensorSize() const {
  std::lock_guard lock(mutex_);
  return limits_.sensor;
}

FrameCameraCapabilities AravisFrameCamera::capabilities() const {
  std::lock_guard lock(mutex_);
  if (!limits_.exposure_feature.empty()) return aravis::capabilitiesOf(limits_);
  FrameCameraCapabilities c;
  c.trigger_modes = {TriggerMode::Software, TriggerMode::Hardware, TriggerMode::FreeRun};
  c.bit_depths = {settings_.bit_depth};
  c.binning = {1};
  return c;
}

FrameSettings AravisFrameCamera::settings() const {
  std::lock_guard lock(mutex_);
  return settings_;
}

aravis::CameraLimits AravisFrameCamera::limits() const {
  std::lock_guard lock(mutex_);
  return limits_;
}

aravis::StreamCounters AravisFrameCamera::streamCounters() const {
  std::lock_guard lock(mutex_);
  return stream_ ? stream_->counters() - baseline_ : last_counters_;
}

Status AravisFrameCamera::doOpen(std::stop_token cancel) {
  std::lock_guard lock(control_);
  // A session from before a disconnect, then the old connection must be gone before a new one asks for
  // the camera's control channel. On a camera that stopped answering that takes ~10 s (Aravis 0.8.26: the
  // stream's last register write, the heartbeat thread's read in flight and the session's leave-control
  // write each run into the GVCP timeout, 5 x 500 ms, and share the device's I/O lock): waited for at
  // most close_timeout, so a reopen on a dead camera fails at once and the caller retries.
  retire();
  if (released_.valid() && released_.wait_for(config_.close_timeout) != std::future_status::ready)
    return error(Code::kUnavailable,
                 fmt::format("camera '{}' stopped answering and its last connection is still being released "
                             "(Aravis' last GVCP writes time out on a camera that is gone); retry in a few "
                             "seconds, once it is powered and connected again",
                             config_.connect.camera));
  if (teardown_.joinable()) teardown_.join();
  lost_.store(false);
  return connectAndConfigure(cancel);
}

Status AravisFrameCamera::connectAndConfigure(const std::stop_token& cancel) {
  auto session = aravis::Session::connect(config_.connect, [relay = lost_relay_] {
    std::lock_guard lock(relay->mutex);
    if (relay->camera) relay->camera->onControlLost();
  });
  // Connecting is one Aravis call that cannot be interrupted; between it and the writes, close() can.
  if (cancel.stop_requested()) return error(Code::kAborted, "open cancelled by close()");
  if (!session.ok()) {
    // Only a name that matched no camera needs another name; a busy or silent camera needs the camera seen
    // to.
    const Code code = session.status().code();
    const bool name_problem = code == Code::kNotFound || code == Code::kInvalidArgument;
    return error(code, fmt::format("{} ({}{})", messageOf(session.status()), config_.camera_key,
                                   name_problem ? ": give the Aravis id, serial number or IP address "
                                                  "`arv-tool-0.8` lists"
                                                : ""));
  }
  aravis::Features& f = (*session)->features();
  for (const auto& [name, value] : config_.features) {
    Status st = f.setFromString(name, value);
    if (!st.ok())
      return error(st.code(), fmt::format("{} ({}.{}: remove it or give a value the camera takes)",
                                          messageOf(st), config_.features_key, name));
  }
  auto packet_size = aravis::setPacketSize(**session, config_.stream.packet_size);
  if (!packet_size.ok()) return error(packet_size.status().code(), messageOf(packet_size.status()));
  if (Status st = aravis::resetCamera(f); !st.ok())
    return error(st.code(),
                 fmt::format("resetting the camera's trigger and acquisition state: {}", messageOf(st)));
  auto limits = aravis::readLimits(f, config_.settings);
  if (!limits.ok()) return error(limits.status().code(), messageOf(limits.status()));
  auto applied = aravis::applySettings(f, *limits, config_.settings, settings());
  if (!applied.ok())
    return error(applied.status().code(),
                 fmt::format("applying the settings: {}", messageOf(applied.status())));
  std::lock_guard lock(mutex_);
  limits_ = *limits;
  settings_ = *applied;
  acquiring_ = false;
  unwrapper_ = aravis::BlockIdUnwrapper((*session)->transport() == aravis::Transport::Usb3Vision
                                            ? aravis::BlockIdWidth::Plain64
                                            : aravis::BlockIdWidth::Wrapping16);
  vendor_ = (*session)->vendor();
  model_ = (*session)->model();
  serial_ = (*session)->serial();
  firmware_ = (*session)->firmware();
  transport_ = std::string(aravis::toString((*session)->transport()));
  packet_size_ = *packet_size;
  session_ = std::move(*session);
  setIdentity(vendor_.empty() ? model_ : fmt::format("{} {}", vendor_, model_), serial_, firmware_);
  return OkStatus();
}

void AravisFrameCamera::doClose() noexcept {
  std::shared_future<void> released;
  {
    std::lock_guard lock(control_);
    released = retire();
  }
  if (released.valid()) released.wait_for(config_.close_timeout);
}

void AravisFrameCamera::onControlLost() {
  // Aravis' heartbeat thread: no Aravis call here, only the flag the next call acts on.
  lost_.store(true);
  if (isOpen()) setState(DeviceState::Disconnected, "Aravis reported the control channel lost");
}

void AravisFrameCamera::countAcquisition(const aravis::StreamCounters& c) {
  countTransport("missing_packets", int64_t(c.missing_packets));
  countTransport("resent_packets", int64_t(c.resent_packets));
  countTransport("frames_never_seen", int64_t(c.missing_frames + c.underruns));
}

std::shared_future<void> AravisFrameCamera::retire() {
  std::shared_ptr<Stream> stream;
  bool acquiring = false;
  aravis::StreamCounters counters;
  {
    std::lock_guard lock(mutex_);
    stream = std::move(stream_);
    if (stream) last_counters_ = stream->counters() - baseline_;
    counters = last_counters_;
    acquiring = std::exchange(acquiring_, false);
  }
  if (acquiring) countAcquisition(counters);
  if (!session_ && !stream) return {};
  if (teardown_.joinable()) teardown_.join();
  auto done = std::make_shared<std::promise<void>>();
  std::shared_future<void> released = done->get_future().share();
  released_ = released;
  const bool stop = acquiring && !lost_.load();
  teardown_ = std::jthread([session = std::move(session_), stream = std::move(stream), done, stop]() mutable {
    // A camera that does not take the stop is gone: no second write to wait out.
    if (stop && session && session->features().execute("AcquisitionStop").ok() &&
        session->features().has("TLParamsLocked"))
      (void)session->features().setInt("TLParamsLocked", 0);
    stream.reset();
    session.reset();
    done->set_value();
  });
  return released;
}

Status AravisFrameCamera::lose(const Status& cause) {
  lost_.store(true);
  setState(DeviceState::Disconnected, messageOf(cause));
  countTransport("disconnects");
  retire();
  return error(Code::kUnavailable,
               fmt::format("{} (the camera stopped answering: check its cable and power; open() reconnects)",
                           messageOf(cause)));
}

Status AravisFrameCamera::requireConnected() {
  if (session_ && (session_->lost() || lost_.load()))
    return lose(absl::UnavailableError("Aravis reported the camera's control channel lost"));
  MVHSI_RETURN_IF_ERROR(requireOpen());
  if (!session_) return error(Code::kUnavailable, "not connected (reopen it)");
  return OkStatus();
}

Status AravisFrameCamera::lostError() {
  std::lock_guard lock(control_);
  Status st = requireConnected();
  return st.ok() ? error(Code::kUnavailable, "the camera was lost") : st;
}

Status AravisFrameCamera::controlError(const Status& status) {
  if (status.code() == Code::kUnavailable) return lose(status);
  return error(status.code(), messageOf(status));
}

StatusOr<FrameSettings> AravisFrameCamera::configure(const FrameSettings& wanted) {
  std::lock_guard lock(control_);
  MVHSI_RETURN_IF_ERROR(requireConnected());
  aravis::CameraLimits limits;
  {
    std::lock_guard state(mutex_);
    if (acquiring_)
      return error(Code::kFailedPrecondition, "cannot change settings while acquiring (stop first)");
    limits = limits_;
  }
  auto applied = aravis::applySettings(session_->features(), limits, config_.settings, wanted);
  if (!applied.ok()) return controlError(applied.status());
  std::lock_guard state(mutex_);
  settings_ = *applied;
  return *applied;
}

StatusOr<std::shared_ptr<Stream>> AravisFrameCamera::streamFor(int buffer_count, bool free_run) {
  // A free-running camera needs the pool to ride out the host's hiccups; a triggered one (snap() asks for
  // one buffer) needs one to fill while the last is read.
  aravis::StreamOptions options = config_.stream;
  options.buffer_count = std::max(buffer_count, free_run ? options.buffer_count : 2);
  MVHSI_ASSIGN_OR_RETURN(const size_t payload, aravis::payloadBytes(*session_));
  std::shared_ptr<Stream> stream;
  {
    std::lock_guard state(mutex_);
    stream = stream_;
  }
  // The stream of the last acquisition serves the next while the frame size holds: snap() starts one per
  // frame, and a fresh stream's first burst meets the kernel's default socket buffer (Aravis enlarges it
  // only at the first packet).
  if (stream && stream->payloadBytes() == payload && stream->bufferCount() >= options.buffer_count) {
    stream->drain();
    return stream;
  }
  {
    std::lock_guard state(mutex_);
    stream_.reset();
  }
  stream.reset();  // released before the new one binds its port
  MVHSI_ASSIGN_OR_RETURN(std::unique_ptr<Stream> created, Stream::create(*session_, options));
  return std::shared_ptr<Stream>(std::move(created));
}

Status AravisFrameCamera::startAcquisition(int buffer_count) {
  if (buffer_count < 1)
    return errorf(Code::kInvalidArgument, "buffer count must be ≥ 1, got {}", buffer_count);
  std::lock_guard lock(control_);
  MVHSI_RETURN_IF_ERROR(requireConnected());
  bool free_run = false;
  {
    std::lock_guard state(mutex_);
    if (acquiring_) return error(Code::kFailedPrecondition, "acquisition already running");
    free_run = settings_.trigger == TriggerMode::FreeRun;
  }
  auto stream = streamFor(buffer_count, free_run);
  if (!stream.ok()) return controlError(stream.status());
  aravis::Features& f = session_->features();
  {
    std::lock_guard state(mutex_);
    stream_ = *stream;
    baseline_ = stream_->counters();
    acquiring_ = true;
    trigger_times_.clear();
    unwrapper_.reset();
    temperature_c_ = 0.0;
  }
  // Read once per acquisition: a getter on every frame would be a GVCP round trip. A camera that does not
  // answer is gone (the stream is already held, so its release goes to the teardown thread); any other
  // failure only leaves the temperature unknown.
  if (f.has("DeviceTemperature")) {
    const StatusOr<double> temperature = f.getFloat("DeviceTemperature");
    if (!temperature.ok() && temperature.status().code() == Code::kUnavailable)
      return lose(temperature.status());
    std::lock_guard state(mutex_);
    temperature_c_ = temperature.value_or(0.0);
  }
  Status st = f.has("TLParamsLocked") ? f.setInt("TLParamsLocked", 1) : OkStatus();
  if (st.ok()) st = f.execute("AcquisitionStart");
  if (!st.ok()) {
    if (st.code() == Code::kUnavailable) return lose(st);
    std::lock_guard state(mutex_);
    acquiring_ = false;
    return error(st.code(), messageOf(st));
  }
  setState(DeviceState::Busy);
  return OkStatus();
}

Status AravisFrameCamera::trigger() {
  std::lock_guard lock(control_);
  MVHSI_RETURN_IF_ERROR(requireConnected());
  {
    std::lock_guard state(mutex_);
    if (!acquiring_) return error(Code::kFailedPrecondition, "trigger without a running acquisition");
    if (settings_.trigger != TriggerMode::Software)
      return errorf(Code::kFailedPrecondition, "software trigger while in {} trigger mode",
                    triggerModeName(settings_.trigger));
  }
  const Clock::WallTime sent = clock_.wallNow();
  if (Status st = session_->features().execute("TriggerSoftware"); !st.ok()) return controlError(st);
  std::lock_guard state(mutex_);
  trigger_times_.push_back(sent);
  return OkStatus();
}

StatusOr<Frame> AravisFrameCamera::waitFrame(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  if (lost_.load()) return lostError();
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::shared_ptr<Stream> stream;
  {
    std::lock_guard state(mutex_);
    if (!acquiring_ || !stream_)
      return error(Code::kFailedPrecondition, "waitFrame without a running acquisition");
    stream = stream_;
  }
  const Clock::TimePoint deadline = clock_.now() + timeout;
  for (;;) {
    if (cancel.stop_requested()) return error(Code::kAborted, "waiting for a frame: cancelled");
    if (lost_.load()) return lostError();  // the dead session goes to the teardown thread
    const auto left = deadline - clock_.now();
    if (left <= Clock::Duration::zero()) break;
    const auto slice = std::min<std::chrono::nanoseconds>(left, config_.pop_slice);
    std::optional<ReceivedBuffer> buffer =
        stream->pop(std::chrono::duration_cast<std::chrono::microseconds>(slice));
    if (!buffer) continue;
    std::optional<uint64_t> index;
    {
      std::lock_guard state(mutex_);
      if (!acquiring_) return error(Code::kAborted, "acquisition stopped while waiting for a frame");
      index = unwrapper_.next(buffer->block_id);
    }
    if (!index) continue;  // a repeat or a straggler from before this acquisition
    return toFrame(*buffer, *index);
  }
  // No frame in time: a camera that still answers one register read is merely not triggered; one that does
  // not is gone (control-lost would say so only seconds later).
  std::lock_guard lock(control_);
  MVHSI_RETURN_IF_ERROR(requireConnected());
  if (Status st = session_->features().probe(); !st.ok()) return lose(st);
  return errorf(Code::kDeadlineExceeded, "no frame within {:.3f} s ({} trigger mode; the camera answers)",
                seconds(timeout), triggerModeName(settings().trigger));
}

StatusOr<Frame> AravisFrameCamera::toFrame(ReceivedBuffer& b, uint64_t index) {
  const aravis::StreamCounters c = streamCounters();
  if (b.status != ARV_BUFFER_STATUS_SUCCESS) {
    countTransport("damaged_frames");
    return errorf(
        Code::kDataLoss,
        "frame {} (block id {}) arrived damaged: {}; this acquisition so far: {} frames good, {} damaged, "
        "{} packets missing, {} resent, {} frames never seen (check the link: cable, packet size, "
        "socket buffer; retry the frame)",
        index, b.block_id, aravis::toString(b.status), c.completed_buffers, c.failures, c.missing_packets,
        c.resent_packets, c.missing_frames);
  }
  if (!b.decode_error.ok())
    return errorf(b.decode_error.code(), "frame {}: {}", index, messageOf(b.decode_error));
  countTransport("frames");
  std::lock_guard state(mutex_);
  Frame frame;
  frame.stream = statisticsOf(c);
  frame.timestamp_source = TimestampSource::Host;  // the camera's tick counter has no epoch
  frame.pixels = std::move(b.pixels);
  frame.bit_depth = b.bit_depth;
  frame.index = index;
  frame.exposure_s = settings_.exposure_s;
  frame.sensor_temperature_c = temperature_c_;
  if (settings_.trigger == TriggerMode::Software && index < trigger_times_.size()) {
    frame.timestamp = trigger_times_[index];  // the exposure starts one command round trip after this
  } else {
    // Aravis stamps the host time at the frame's last packet: the exposure started an exposure (and a
    // read-out, not known here) earlier.
    const auto host = Clock::WallTime(
        std::chrono::duration_cast<Clock::WallTime::duration>(std::chrono::nanoseconds(b.host_timestamp_ns)));
    frame.timestamp = host - std::chrono::duration_cast<Clock::WallTime::duration>(
                                 std::chrono::duration<double>(settings_.exposure_s));
  }
  return frame;
}

Status AravisFrameCamera::stopAcquisition() {
  std::lock_guard lock(control_);
  bool acquiring = false;
  aravis::StreamCounters counters;
  {
    std::lock_guard state(mutex_);
    acquiring = std::exchange(acquiring_, false);
    if (stream_) counters = stream_->counters() - baseline_;
  }
  if (acquiring) countAcquisition(counters);
  Status result;
  if (acquiring && session_ && !lost_.load()) {
    aravis::Features& f = session_->features();
    Status st = f.execute("AcquisitionStop");
    if (st.ok() && f.has("TLParamsLocked")) st = f.setInt("TLParamsLocked", 0);
    if (!st.ok()) result = controlError(st);  // a lost camera's stream goes to the teardown thread
  }
  if (state() == DeviceState::Busy) setState(DeviceState::Ready);
  return result;
}

void AravisFrameCamera::registerProperties() {
  PropertySet& p = properties();
  addFrameSettingsProperties(
      p, {.current = [this] { return settings(); },
          .apply = [this](const FrameSettings& s) -> Status {
            if (!isOpen()) {  // checked against the camera at the next open()
              std::lock_guard state(mutex_);
              settings_ = s;
              return OkStatus();
            }
            return configure(s).status();
          },
          .trigger_modes = {TriggerMode::Software, TriggerMode::Hardware, TriggerMode::FreeRun}});
  auto text = [&](const char* name, const char* description, std::string AravisFrameCamera::*field) {
    p.add({.name = name, .type = PropertyType::String, .description = description, .read_only = true},
          [this, field] {
            std::lock_guard state(mutex_);
            return PropertyValue(this->*field);
          });
  };
  text("camera_vendor", "vendor the camera reports (DeviceVendorName)", &AravisFrameCamera::vendor_);
  text("camera_model", "model the camera reports (DeviceModelName)", &AravisFrameCamera::model_);
  text("camera_serial", "serial number the camera reports", &AravisFrameCamera::serial_);
  text("camera_firmware", "firmware version the camera reports", &AravisFrameCamera::firmware_);
  text("transport", "GigE Vision, USB3 Vision or Aravis Fake", &AravisFrameCamera::transport_);
  p.add({.name = "packet_size",
         .type = PropertyType::Int,
         .unit = "B",
         .description = "GVSP packet size in use (GigE Vision)",
         .read_only = true},
        [this] {
          std::lock_guard state(mutex_);
          return PropertyValue(int64_t(packet_size_));
        });
  auto limit = [&](const char* name, const char* unit, const char* description, auto getter) {
    p.add({.name = name,
           .type = PropertyType::Double,
           .unit = unit,
           .description = description,
           .read_only = true},
          [this, getter] { return PropertyValue(double(getter(limits()))); });
  };
  limit("sensor_width", "px", "sensor width", [](const aravis::CameraLimits& l) { return l.sensor.width; });
  limit("sensor_height", "px", "sensor height",
        [](const aravis::CameraLimits& l) { return l.sensor.height; });
  limit("min_exposure_s", "s", "shortest exposure",
        [](const aravis::CameraLimits& l) { return l.min_exposure_s; });
  limit("max_exposure_s", "s", "longest exposure",
        [](const aravis::CameraLimits& l) { return l.max_exposure_s; });
  limit("max_gain", "", "highest linear gain", [](const aravis::CameraLimits& l) { return l.max_gain; });
  auto counter = [&](const char* name, const char* description, uint64_t aravis::StreamCounters::*field) {
    p.add({.name = name, .type = PropertyType::Int, .description = description, .read_only = true},
          [this, field] { return PropertyValue(int64_t(streamCounters().*field)); });
  };
  counter("stream_completed_buffers", "frames received whole (this or the last acquisition)",
          &aravis::StreamCounters::completed_buffers);
  counter("stream_failures", "frames received damaged", &aravis::StreamCounters::failures);
  counter("stream_underruns", "frames dropped for want of a free buffer", &aravis::StreamCounters::underruns);
  counter("stream_missing_frames", "block ids never seen", &aravis::StreamCounters::missing_frames);
  counter("stream_missing_packets", "GVSP packets missing", &aravis::StreamCounters::missing_packets);
  counter("stream_resent_packets", "GVSP packets the camera resent", &aravis::StreamCounters::resent_packets);
}

}  // namespace mvhsi::drivers
