// SPDX-License-Identifier: Apache-2.0
// LinuxV4l2Device: V4l2Device on a kernel node through plain ioctls. libv4l2 is not used: its format
// emulation would hand a 16-bit camera's frames over as 8-bit RGB, and this backend wants the native formats.
#include "drivers/transport/v4l2_device.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace mvhsi::drivers::transport {

std::string fourccName(uint32_t fourcc) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) {
    const char c = char((fourcc >> (8 * i)) & 0xff);
    s[size_t(i)] = (c >= 32 && c < 127) ? c : '?';
  }
  return s;
}

namespace {

// One memory-mapped buffer.
class Mapping {
 public:
  Mapping(void* address, size_t length) : address_(address), length_(length) {}
  Mapping(const Mapping&) = delete;
  Mapping& operator=(const Mapping&) = delete;
  Mapping(Mapping&& o) noexcept : address_(std::exchange(o.address_, MAP_FAILED)), length_(o.length_) {}
  ~Mapping() {
    if (address_ != MAP_FAILED) ::munmap(address_, length_);
  }
  std::span<const uint8_t> bytes() const { return {static_cast<const uint8_t*>(address_), length_}; }

 private:
  void* address_;
  size_t length_;
};

class LinuxV4l2Device final : public V4l2Device {
 public:
  LinuxV4l2Device(std::string path, int fd) : path_(std::move(path)), fd_(fd) {}
  ~LinuxV4l2Device() override {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (streaming_) ioctlRaw(VIDIOC_STREAMOFF, &type);
    maps_.clear();
    ::close(fd_);
  }

  const std::string& path() const override { return path_; }
  bool vanished() const override { return vanished_; }

  StatusOr<V4l2Capabilities> queryCapabilities() override {
    v4l2_capability cap{};
    MVHSI_RETURN_IF_ERROR(call(VIDIOC_QUERYCAP, &cap, "VIDIOC_QUERYCAP"));
    V4l2Capabilities out;
    out.driver = reinterpret_cast<const char*>(cap.driver);
    out.card = reinterpret_cast<const char*>(cap.card);
    out.bus_info = reinterpret_cast<const char*>(cap.bus_info);
    out.device_caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    return out;
  }

  StatusOr<std::vector<V4l2FormatDescription>> enumFormats() override {
    std::vector<V4l2FormatDescription> out;
    for (uint32_t i = 0;; ++i) {
      v4l2_fmtdesc d{};
      d.index = i;
      d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      if (ioctlRaw(VIDIOC_ENUM_FMT, &d) < 0) {
        if (errno == EINVAL) break;  // past the last format
        return fromErrno(errno, "VIDIOC_ENUM_FMT");
      }
      out.push_back({d.pixelformat, reinterpret_cast<const char*>(d.description),
                     (d.flags & V4L2_FMT_FLAG_COMPRESSED) != 0});
    }
    return out;
  }

  StatusOr<std::vector<V4l2Format>> enumFrameSizes(uint32_t fourcc) override {
    std::vector<V4l2Format> out;
    for (uint32_t i = 0;; ++i) {
      v4l2_frmsizeenum s{};
      s.index = i;
      s.pixel_format = fourcc;
      if (ioctlRaw(VIDIOC_ENUM_FRAMESIZES, &s) < 0) {
        if (errno == EINVAL || errno == ENOTTY) break;
        return fromErrno(errno, "VIDIOC_ENUM_FRAMESIZES");
      }
      if (s.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        out.push_back({s.discrete.width, s.discrete.height, fourcc, 0, 0});
      } else {
        out.push_back({s.stepwise.max_width, s.stepwise.max_height, fourcc, 0, 0});
        break;
      }
    }
    return out;
  }

  StatusOr<V4l2Format> getFormat() override {
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    MVHSI_RETURN_IF_ERROR(call(VIDIOC_G_FMT, &f, "VIDIOC_G_FMT"));
    return toFormat(f);
  }

  StatusOr<V4l2Format> setFormat(const V4l2Format& format) override {
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.width = format.width;
    f.fmt.pix.height = format.height;
    f.fmt.pix.pixelformat = format.fourcc;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    MVHSI_RETURN_IF_ERROR(call(VIDIOC_S_FMT, &f, "VIDIOC_S_FMT"));
    return toFormat(f);
  }

  StatusOr<V4l2ControlInfo> queryControl(uint32_t id) override {
    v4l2_queryctrl q{};
    q.id = id;
    if (ioctlRaw(VIDIOC_QUERYCTRL, &q) < 0) {
      if (errno == EINVAL) return absl::NotFoundError(fmt::format("{}: no control 0x{:08x}", path_, id));
      return fromErrno(errno, "VIDIOC_QUERYCTRL");
    }
    return V4l2ControlInfo{
        q.id,   reinterpret_cast<const char*>(q.name), q.type, q.minimum, q.maximum, q.step, q.default_value,
        q.flags};
  }

  StatusOr<int64_t> getControl(uint32_t id) override {
    v4l2_control c{};
    c.id = id;
    MVHSI_RETURN_IF_ERROR(call(VIDIOC_G_CTRL, &c, fmt::format("VIDIOC_G_CTRL 0x{:08x}", id)));
    return int64_t(c.value);
  }

  Status setControl(uint32_t id, int64_t value) override {
    v4l2_control c{};
    c.id = id;
    c.value = int32_t(value);
    return call(VIDIOC_S_CTRL, &c, fmt::format("VIDIOC_S_CTRL 0x{:08x} = {}", id, value));
  }

  StatusOr<int> requestBuffers(int count) override {
    maps_.clear();
    v4l2_requestbuffers r{};
    r.count = uint32_t(std::max(0, count));
    r.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    r.memory = V4L2_MEMORY_MMAP;
    MVHSI_RETURN_IF_ERROR(call(VIDIOC_REQBUFS, &r, "VIDIOC_REQBUFS"));
    maps_.resize(r.count);
    return int(r.count);
  }

  StatusOr<std::span<const uint8_t>> mapBuffer(int index) override {
    if (index < 0 || size_t(index) >= maps_.size())
      return absl::InvalidArgumentError(fmt::format("{}: buffer {} was not requested", path_, index));
    if (!maps_[size_t(index)]) {
      v4l2_buffer b{};
      b.index = uint32_t(index);
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      MVHSI_RETURN_IF_ERROR(call(VIDIOC_QUERYBUF, &b, "VIDIOC_QUERYBUF"));
      void* address = ::mmap(nullptr, b.length, PROT_READ, MAP_SHARED, fd_, b.m.offset);
      if (address == MAP_FAILED) return fromErrno(errno, "mmap");
      maps_[size_t(index)] = std::make_unique<Mapping>(address, b.length);
    }
    return maps_[size_t(index)]->bytes();
  }

  Status queueBuffer(int index) override {
    v4l2_buffer b{};
    b.index = uint32_t(index);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    return call(VIDIOC_QBUF, &b, "VIDIOC_QBUF");
  }

  StatusOr<V4l2Dequeued> dequeueBuffer(std::chrono::nanoseconds timeout) override {
    using std::chrono::steady_clock;
    const auto deadline = steady_clock::now() + timeout;
    for (;;) {
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      if (ioctlRaw(VIDIOC_DQBUF, &b) == 0)
        return V4l2Dequeued{
            b.index, b.bytesused, b.sequence, b.flags,
            std::chrono::seconds(b.timestamp.tv_sec) + std::chrono::microseconds(b.timestamp.tv_usec)};
      if (errno != EAGAIN) return fromErrno(errno, "VIDIOC_DQBUF");
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - steady_clock::now());
      if (left.count() <= 0)
        return absl::DeadlineExceededError(fmt::format("{}: no frame within {:.3f} s", path_,
                                                       std::chrono::duration<double>(timeout).count()));
      pollfd p{fd_, POLLIN, 0};
      const int n = ::poll(&p, 1, int(left.count()));
      if (n < 0 && errno != EINTR) return fromErrno(errno, "poll");
      if (n > 0 && (p.revents & (POLLERR | POLLHUP)) && !(p.revents & POLLIN)) {
        // An unplugged node reports POLLERR; DQBUF then says ENODEV.
        if (ioctlRaw(VIDIOC_DQBUF, &b) < 0 && errno != EAGAIN) return fromErrno(errno, "VIDIOC_DQBUF");
      }
    }
  }

  Status streamOn() override {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    MVHSI_RETURN_IF_ERROR(call(VIDIOC_STREAMON, &type, "VIDIOC_STREAMON"));
    streaming_ = true;
    return OkStatus();
  }

  Status streamOff() override {
    streaming_ = false;
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    return call(VIDIOC_STREAMOFF, &type, "VIDIOC_STREAMOFF");
  }

 private:
  int ioctlRaw(unsigned long request, const void* arg) {
    int r;
    do r = ::ioctl(fd_, request, const_cast<void*>(arg));
    while (r < 0 && errno == EINTR);
    return r;
  }

  Status call(unsigned long request, void* arg, std::string_view what) {
    if (ioctlRaw(request, arg) < 0) return fromErrno(errno, what);
    return OkStatus();
  }

  Status fromErrno(int err, std::string_view what) {
    const std::string msg = fmt::format("{}: {} failed: {}", path_, what, std::strerror(err));
    switch (err) {
      case ENODEV:
      case ENXIO:
      case EIO:
      case ESHUTDOWN:
        vanished_ = true;
        return absl::UnavailableError(msg + " (the camera vanished: check its cable, then reopen)");
      case EBUSY:
        return absl::UnavailableError(msg + " (another application is using the camera)");
      case EINVAL:
      case ERANGE:
        return absl::InvalidArgumentError(msg);
      case ENOTTY:
        return absl::UnimplementedError(msg + " (the driver does not support this ioctl)");
      case EACCES:
      case EPERM:
        return absl::PermissionDeniedError(msg);
      default:
        return absl::InternalError(msg);
    }
  }

  static V4l2Format toFormat(const v4l2_format& f) {
    return {f.fmt.pix.width, f.fmt.pix.height, f.fmt.pix.pixelformat, f.fmt.pix.bytesperline,
            f.fmt.pix.sizeimage};
  }

  std::string path_;
  int fd_;
  bool vanished_ = false;
  bool streaming_ = false;
  std::vector<std::unique_ptr<Mapping>> maps_;
};

StatusOr<std::unique_ptr<V4l2Device>> openLinux(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    const std::string msg = fmt::format("{}: cannot open: {}", path, std::strerror(err));
    if (err == ENOENT || err == ENODEV || err == ENXIO)
      return absl::NotFoundError(msg +
                                 " (is the camera plugged in? `v4l2-ctl --list-devices` lists the nodes)");
    if (err == EACCES || err == EPERM)
      return absl::PermissionDeniedError(msg + " (the daemon's user needs the 'video' group)");
    if (err == EBUSY) return absl::UnavailableError(msg + " (another application is using the camera)");
    return absl::UnavailableError(msg);
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISCHR(st.st_mode)) {
    ::close(fd);
    return absl::InvalidArgumentError(fmt::format("{}: not a video device node", path));
  }
  return std::unique_ptr<V4l2Device>(std::make_unique<LinuxV4l2Device>(path, fd));
}

}  // namespace

V4l2Opener linuxV4l2Opener() { return &openLinux; }

}  // namespace mvhsi::drivers::transport
