// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/v4l2_device_fake.h"

#include <fmt/format.h>

#include <algorithm>
#include <deque>
#include <map>

namespace mvhsi::drivers::transport {

namespace {
uint32_t bytesPerPixel(uint32_t fourcc) { return fourcc == V4L2_PIX_FMT_GREY ? 1 : 2; }
}  // namespace

uint16_t fakeV4l2Pixel(uint32_t fourcc, int x, int y, uint32_t sequence) {
  const uint32_t v = uint32_t(x + y) + sequence;
  switch (fourcc) {
    case V4L2_PIX_FMT_Y16:
      return uint16_t(v & 0xffff);
    case V4L2_PIX_FMT_Y12:
      return uint16_t(v & 0x0fff);
    default:
      return uint16_t(v & 0xff);
  }
}

struct FakeV4l2Camera::State {
  State(FakeV4l2Config c, Clock& k) : config(std::move(c)), clock(k) { resetNode(); }

  void resetNode() {
    controls = {{V4L2_CID_EXPOSURE_ABSOLUTE, config.exposure_default},
                {V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_APERTURE_PRIORITY},
                {V4L2_CID_GAIN, config.gain_min}};
    const cv::Size s = config.sizes.empty() ? cv::Size(640, 480) : config.sizes.front();
    format = snap({uint32_t(s.width), uint32_t(s.height), config.formats.front(), 0, 0});
    buffers.clear();
    queued.clear();
    streaming = false;
  }

  V4l2Format snap(V4l2Format f) const {
    if (std::find(config.formats.begin(), config.formats.end(), f.fourcc) == config.formats.end())
      f.fourcc = config.formats.front();  // drivers substitute a format they have rather than fail
    cv::Size best = config.sizes.front();
    for (const cv::Size& s : config.sizes)
      if (std::abs(int64_t(s.area()) - int64_t(f.width) * f.height) <
          std::abs(int64_t(best.area()) - int64_t(f.width) * f.height))
        best = s;
    f.width = uint32_t(best.width);
    f.height = uint32_t(best.height);
    f.bytes_per_line = f.width * bytesPerPixel(f.fourcc);
    f.size_image = f.bytes_per_line * f.height;
    return f;
  }

  Clock::Duration period() const {
    const auto exposure = std::chrono::microseconds(100 * controls.at(V4L2_CID_EXPOSURE_ABSOLUTE));
    return std::max<Clock::Duration>(config.frame_period, exposure);
  }

  void fill(std::vector<uint8_t>& buffer, uint32_t sequence) const {
    for (uint32_t y = 0; y < format.height; ++y) {
      uint8_t* line = buffer.data() + size_t(y) * format.bytes_per_line;
      for (uint32_t x = 0; x < format.width; ++x) {
        const uint16_t v = fakeV4l2Pixel(format.fourcc, int(x), int(y), sequence);
        if (format.fourcc == V4L2_PIX_FMT_GREY) {
          line[x] = uint8_t(v);
        } else if (format.fourcc == V4L2_PIX_FMT_YUYV) {
          line[2 * x] = uint8_t(v);
          line[2 * x + 1] = 128;  // U / V
        } else {
          line[2 * x] = uint8_t(v & 0xff);
          line[2 * x + 1] = uint8_t(v >> 8);
        }
      }
    }
  }

  FakeV4l2Config config;
  Clock& clock;
  mutable std::mutex mutex;
  bool vanished = false;
  bool busy = false;
  int generation = 0;  // bumped when the node vanishes: older handles stay dead after it reappears
  int opens = 0;
  std::map<uint32_t, int64_t> controls;
  V4l2Format format;
  std::vector<std::vector<uint8_t>> buffers;
  std::deque<int> queued;
  bool streaming = false;
  Clock::TimePoint stream_start{};
  uint32_t next_sequence = 0;
  int stall = 0;
  int drop = 0;
  bool damage = false;
};

namespace {

class FakeHandle final : public V4l2Device {
 public:
  using State = FakeV4l2Camera::State;
  FakeHandle(std::shared_ptr<State> state, int generation)
      : state_(std::move(state)), generation_(generation), path_(state_->config.path) {}

  const std::string& path() const override { return path_; }
  bool vanished() const override {
    std::lock_guard lock(state_->mutex);
    return dead();
  }

  StatusOr<V4l2Capabilities> queryCapabilities() override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_QUERYCAP"));
    return V4l2Capabilities{state_->config.driver, state_->config.card, "fake:0", state_->config.device_caps};
  }

  StatusOr<std::vector<V4l2FormatDescription>> enumFormats() override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_ENUM_FMT"));
    std::vector<V4l2FormatDescription> out;
    for (uint32_t f : state_->config.formats) out.push_back({f, fourccName(f), false});
    return out;
  }

  StatusOr<std::vector<V4l2Format>> enumFrameSizes(uint32_t fourcc) override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_ENUM_FRAMESIZES"));
    std::vector<V4l2Format> out;
    for (const cv::Size& s : state_->config.sizes)
      out.push_back({uint32_t(s.width), uint32_t(s.height), fourcc, 0, 0});
    return out;
  }

  StatusOr<V4l2Format> getFormat() override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_G_FMT"));
    return state_->format;
  }

  StatusOr<V4l2Format> setFormat(const V4l2Format& format) override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_S_FMT"));
    if (!state_->buffers.empty())
      return absl::UnavailableError(fmt::format("{}: VIDIOC_S_FMT failed: Device or resource busy", path_));
    state_->format = state_->snap(format);
    return state_->format;
  }

  StatusOr<V4l2ControlInfo> queryControl(uint32_t id) override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_QUERYCTRL"));
    const FakeV4l2Config& c = state_->config;
    if ((id == V4L2_CID_EXPOSURE_ABSOLUTE || id == V4L2_CID_EXPOSURE_AUTO) && c.has_exposure) {
      if (id == V4L2_CID_EXPOSURE_AUTO)
        return V4l2ControlInfo{
            id, "Auto Exposure", V4L2_CTRL_TYPE_MENU, 0, 3, 1, V4L2_EXPOSURE_APERTURE_PRIORITY, 0};
      return V4l2ControlInfo{id,
                             "Exposure Time, Absolute",
                             V4L2_CTRL_TYPE_INTEGER,
                             c.exposure_min,
                             c.exposure_max,
                             1,
                             c.exposure_default,
                             0};
    }
    if (id == V4L2_CID_GAIN && c.has_gain)
      return V4l2ControlInfo{id, "Gain", V4L2_CTRL_TYPE_INTEGER, c.gain_min, c.gain_max, 1, c.gain_min, 0};
    return absl::NotFoundError(fmt::format("{}: no control 0x{:08x}", path_, id));
  }

  StatusOr<int64_t> getControl(uint32_t id) override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_G_CTRL"));
    auto it = state_->controls.find(id);
    if (it == state_->controls.end() || !hasControl(id))
      return absl::InvalidArgumentError(
          fmt::format("{}: VIDIOC_G_CTRL 0x{:08x} failed: Invalid argument", path_, id));
    return it->second;
  }

  Status setControl(uint32_t id, int64_t value) override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_S_CTRL"));
    const FakeV4l2Config& c = state_->config;
    int64_t lo = 0, hi = 3;
    if (id == V4L2_CID_EXPOSURE_ABSOLUTE) lo = c.exposure_min, hi = c.exposure_max;
    if (id == V4L2_CID_GAIN) lo = c.gain_min, hi = c.gain_max;
    if (!hasControl(id) || value < lo || value > hi)
      return absl::InvalidArgumentError(
          fmt::format("{}: VIDIOC_S_CTRL 0x{:08x} = {} failed: Invalid argument", path_, id, value));
    // As on UVC cameras, the absolute exposure is read-only while auto exposure is on.
    if (id == V4L2_CID_EXPOSURE_ABSOLUTE && state_->controls[V4L2_CID_EXPOSURE_AUTO] != V4L2_EXPOSURE_MANUAL)
      return absl::PermissionDeniedError(fmt::format(
          "{}: VIDIOC_S_CTRL 0x{:08x} failed: Permission denied (auto exposure is on)", path_, id));
    state_->controls[id] = value;
    return OkStatus();
  }

  StatusOr<int> requestBuffers(int count) override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_REQBUFS"));
    if (state_->streaming)
      return absl::UnavailableError(fmt::format("{}: VIDIOC_REQBUFS failed: Device or resource busy", path_));
    state_->queued.clear();
    state_->buffers.assign(size_t(std::max(0, count)), std::vector<uint8_t>(state_->format.size_image));
    return int(state_->buffers.size());
  }

  StatusOr<std::span<const uint8_t>> mapBuffer(int index) override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("mmap"));
    if (index < 0 || size_t(index) >= state_->buffers.size())
      return absl::InvalidArgumentError(fmt::format("{}: buffer {} was not requested", path_, index));
    const auto& b = state_->buffers[size_t(index)];
    return std::span<const uint8_t>(b.data(), b.size());
  }

  Status queueBuffer(int index) override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_QBUF"));
    auto& q = state_->queued;
    if (index < 0 || size_t(index) >= state_->buffers.size() ||
        std::find(q.begin(), q.end(), index) != q.end())
      return absl::InvalidArgumentError(
          fmt::format("{}: VIDIOC_QBUF {} failed: Invalid argument", path_, index));
    q.push_back(index);
    return OkStatus();
  }

  StatusOr<V4l2Dequeued> dequeueBuffer(std::chrono::nanoseconds timeout) override {
    std::unique_lock lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_DQBUF"));
    if (!state_->streaming)
      return absl::InvalidArgumentError(fmt::format("{}: VIDIOC_DQBUF failed: Invalid argument", path_));
    Clock& clock = state_->clock;
    const Clock::TimePoint give_up = clock.now() + timeout;
    const uint32_t sequence = state_->next_sequence + uint32_t(state_->drop);
    const Clock::TimePoint ready = state_->stream_start + state_->period() * (int64_t(sequence) + 1);
    if (state_->stall > 0 || state_->queued.empty() || ready > give_up) {
      if (state_->stall > 0) --state_->stall;
      lock.unlock();
      clock.sleepUntil(give_up);
      return absl::DeadlineExceededError(
          fmt::format("{}: no frame within {:.3f} s", path_, std::chrono::duration<double>(timeout).count()));
    }
    lock.unlock();
    clock.sleepUntil(ready);
    lock.lock();
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_DQBUF"));
    if (!state_->streaming || state_->queued.empty())
      return absl::InvalidArgumentError(fmt::format("{}: VIDIOC_DQBUF failed: stream stopped", path_));
    const int index = state_->queued.front();
    state_->queued.pop_front();
    state_->fill(state_->buffers[size_t(index)], sequence);
    state_->drop = 0;
    state_->next_sequence = sequence + 1;
    uint32_t flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
    if (std::exchange(state_->damage, false)) flags |= V4L2_BUF_FLAG_ERROR;
    return V4l2Dequeued{uint32_t(index), state_->format.size_image, sequence, flags,
                        std::chrono::duration_cast<std::chrono::nanoseconds>(ready.time_since_epoch())};
  }

  Status streamOn() override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_STREAMON"));
    if (state_->buffers.empty())
      return absl::InvalidArgumentError(fmt::format("{}: VIDIOC_STREAMON failed: no buffers", path_));
    state_->streaming = true;
    state_->stream_start = state_->clock.now();
    state_->next_sequence = 0;
    return OkStatus();
  }

  Status streamOff() override {
    std::lock_guard lock(state_->mutex);
    MVHSI_RETURN_IF_ERROR(alive("VIDIOC_STREAMOFF"));
    state_->streaming = false;
    state_->queued.clear();
    return OkStatus();
  }

  ~FakeHandle() override {
    std::lock_guard lock(state_->mutex);
    if (dead()) return;
    // Closing the node stops streaming and frees its buffers, as the kernel does.
    state_->streaming = false;
    state_->queued.clear();
    state_->buffers.clear();
  }

 private:
  bool dead() const { return state_->vanished || generation_ != state_->generation; }
  bool hasControl(uint32_t id) const {
    if (id == V4L2_CID_EXPOSURE_ABSOLUTE || id == V4L2_CID_EXPOSURE_AUTO) return state_->config.has_exposure;
    if (id == V4L2_CID_GAIN) return state_->config.has_gain;
    return false;
  }
  Status alive(std::string_view what) const {
    if (!dead()) return OkStatus();
    return absl::UnavailableError(fmt::format(
        "{}: {} failed: No such device (the camera vanished: check its cable, then reopen)", path_, what));
  }

  std::shared_ptr<State> state_;
  int generation_;
  std::string path_;
};

}  // namespace

FakeV4l2Camera::FakeV4l2Camera(FakeV4l2Config config, Clock& clock)
    : state_(std::make_shared<State>(std::move(config), clock)) {}

FakeV4l2Camera::~FakeV4l2Camera() = default;

V4l2Opener FakeV4l2Camera::opener() {
  return [state = state_](const std::string& path) -> StatusOr<std::unique_ptr<V4l2Device>> {
    std::lock_guard lock(state->mutex);
    if (path != state->config.path || state->vanished)
      return absl::NotFoundError(fmt::format("{}: cannot open: No such file or directory", path));
    if (state->busy)
      return absl::UnavailableError(fmt::format(
          "{}: cannot open: Device or resource busy (another application is using the camera)", path));
    ++state->opens;
    return std::unique_ptr<V4l2Device>(std::make_unique<FakeHandle>(state, state->generation));
  };
}

void FakeV4l2Camera::vanish() {
  std::lock_guard lock(state_->mutex);
  state_->vanished = true;
  ++state_->generation;
}

void FakeV4l2Camera::reappear() {
  std::lock_guard lock(state_->mutex);
  state_->vanished = false;
  state_->resetNode();
}

void FakeV4l2Camera::setBusy(bool busy) {
  std::lock_guard lock(state_->mutex);
  state_->busy = busy;
}

void FakeV4l2Camera::stallFrames(int count) {
  std::lock_guard lock(state_->mutex);
  state_->stall += count;
}

void FakeV4l2Camera::dropFrames(int count) {
  std::lock_guard lock(state_->mutex);
  state_->drop += count;
}

void FakeV4l2Camera::damageNextFrame() {
  std::lock_guard lock(state_->mutex);
  state_->damage = true;
}

int64_t FakeV4l2Camera::control(uint32_t id) const {
  std::lock_guard lock(state_->mutex);
  auto it = state_->controls.find(id);
  return it == state_->controls.end() ? 0 : it->second;
}

V4l2Format FakeV4l2Camera::format() const {
  std::lock_guard lock(state_->mutex);
  return state_->format;
}

bool FakeV4l2Camera::streaming() const {
  std::lock_guard lock(state_->mutex);
  return state_->streaming;
}

int FakeV4l2Camera::opens() const {
  std::lock_guard lock(state_->mutex);
  return state_->opens;
}

int FakeV4l2Camera::queuedBuffers() const {
  std::lock_guard lock(state_->mutex);
  return int(state_->queued.size());
}

}  // namespace mvhsi::drivers::transport
