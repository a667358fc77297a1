// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/pty_device_host.h"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <sys/eventfd.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace mvhsi::drivers::transport {

using Code = absl::StatusCode;

StatusOr<std::unique_ptr<PtyDeviceHost>> PtyDeviceHost::start(SerialPeer& peer, Clock& clock,
                                                              std::string link_path) {
  std::unique_ptr<PtyDeviceHost> host(new PtyDeviceHost(peer, clock, std::move(link_path)));
  host->wake_.reset(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK));
  if (!host->wake_.valid())
    return Status(Code::kInternal, fmt::format("pty host: eventfd: {}", std::strerror(errno)));
  {
    std::lock_guard lock(host->mutex_);
    MVHSI_RETURN_IF_ERROR(host->openPty());
  }
  PtyDeviceHost* self = host.get();
  host->thread_ = std::jthread([self](std::stop_token stop) { self->run(stop); });
  return host;
}

PtyDeviceHost::PtyDeviceHost(SerialPeer& peer, Clock& clock, std::string link_path)
    : peer_(peer), clock_(clock), link_path_(std::move(link_path)) {}

PtyDeviceHost::~PtyDeviceHost() {
  thread_.request_stop();
  const uint64_t one = 1;
  if (wake_.valid()) [[maybe_unused]]
    auto n = ::write(wake_.get(), &one, sizeof one);
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mutex_);
  closePty();
  if (!link_path_.empty()) {
    std::error_code ec;
    std::filesystem::remove(link_path_, ec);
  }
}

std::string PtyDeviceHost::path() const {
  std::lock_guard lock(mutex_);
  return link_path_.empty() ? pty_path_ : link_path_;
}

Status PtyDeviceHost::openPty() {
  int master = -1, slave = -1;
  char name[128] = {};
  termios raw{};
  ::cfmakeraw(&raw);
  if (::openpty(&master, &slave, name, &raw, nullptr) != 0)
    return Status(Code::kInternal, fmt::format("pty host: openpty: {}", std::strerror(errno)));
  master_.reset(master);
  slave_.reset(slave);
  ::fcntl(master, F_SETFL, ::fcntl(master, F_GETFL) | O_NONBLOCK);
  ::fcntl(master, F_SETFD, FD_CLOEXEC);
  ::fcntl(slave, F_SETFD, FD_CLOEXEC);
  pty_path_ = name;
  pending_out_.clear();
  if (!link_path_.empty()) {
    // Repoint atomically: a backend reopening meanwhile sees the old or the new pty, never no link.
    const std::string tmp = link_path_ + ".new";
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    std::filesystem::create_symlink(pty_path_, tmp, ec);
    if (!ec) std::filesystem::rename(tmp, link_path_, ec);
    if (ec) return Status(Code::kInternal, fmt::format("pty host: link {}: {}", link_path_, ec.message()));
  }
  return OkStatus();
}

void PtyDeviceHost::closePty() {
  master_.reset();
  slave_.reset();
  pending_out_.clear();
}

void PtyDeviceHost::request(Request r) {
  std::unique_lock lock(mutex_);
  request_ = r;
  const uint64_t one = 1;
  [[maybe_unused]] auto n = ::write(wake_.get(), &one, sizeof one);
  done_.wait(lock, [this] { return request_ == Request::None; });
}

void PtyDeviceHost::hangUp() { request(Request::HangUp); }

Status PtyDeviceHost::replug() {
  request(Request::Replug);
  std::lock_guard lock(mutex_);
  return request_status_;
}

void PtyDeviceHost::run(std::stop_token stop) {
  while (!stop.stop_requested()) {
    int timeout_ms = 20;  // also how soon a peer's own hang-up is noticed
    if (auto next = peer_.nextEventAt()) {
      const auto wait = std::chrono::ceil<std::chrono::milliseconds>(*next - clock_.now()).count();
      timeout_ms = int(std::clamp<long>(wait, 0, timeout_ms));
    }
    serveOnce(timeout_ms);
  }
}

void PtyDeviceHost::serveOnce(int timeout_ms) {
  int master;
  bool want_write;
  {
    std::lock_guard lock(mutex_);
    master = master_.get();
    want_write = !pending_out_.empty();
  }
  pollfd fds[2] = {{.fd = wake_.get(), .events = POLLIN, .revents = 0},
                   {.fd = master, .events = short(POLLIN | (want_write ? POLLOUT : 0)), .revents = 0}};
  ::poll(fds, master >= 0 ? 2 : 1, timeout_ms);

  std::lock_guard lock(mutex_);
  if (fds[0].revents & POLLIN) {
    uint64_t count;
    [[maybe_unused]] auto n = ::read(wake_.get(), &count, sizeof count);
  }
  if (request_ != Request::None) {
    closePty();
    request_status_ = request_ == Request::Replug ? openPty() : OkStatus();
    request_ = Request::None;
    done_.notify_all();
    return;
  }
  if (!master_.valid()) return;
  char buffer[512];
  for (;;) {
    const ssize_t n = ::read(master_.get(), buffer, sizeof buffer);
    if (n <= 0) break;
    peer_.receive(std::string_view(buffer, size_t(n)), clock_.now());
  }
  pending_out_ += peer_.takeOutput(clock_.now());
  if (peer_.hungUp()) {
    closePty();
    return;
  }
  while (!pending_out_.empty()) {
    const ssize_t n = ::write(master_.get(), pending_out_.data(), pending_out_.size());
    if (n <= 0) break;
    pending_out_.erase(0, size_t(n));
  }
}

}  // namespace mvhsi::drivers::transport
