// SPDX-License-Identifier: Apache-2.0
// Serves a SerialPeer (a device simulator) on a pseudo-terminal from a thread of its own, so a backend
// opens a real tty path and runs through termios, poll() and the kernel's line handling as on the bench.
// hangUp() closes the pty's master: the backend sees what an unplugged USB adapter gives (POLLHUP / EIO).
// replug() makes a new pty behind the same symlink, as udev re-creates /dev/serial/by-id/… after a replug.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "core/base/clock.h"
#include "core/base/status.h"
#include "drivers/transport/serial_peer.h"
#include "drivers/transport/termios_serial_port.h"

namespace mvhsi::drivers::transport {

class PtyDeviceHost {
 public:
  // `link_path` (optional) becomes a symlink to the current pty; path() is then that link.
  static StatusOr<std::unique_ptr<PtyDeviceHost>> start(SerialPeer& peer, Clock& clock,
                                                        std::string link_path = "");
  ~PtyDeviceHost();
  PtyDeviceHost(const PtyDeviceHost&) = delete;
  PtyDeviceHost& operator=(const PtyDeviceHost&) = delete;

  // What a backend's `port` should name.
  std::string path() const;
  // Pulls the cable: the master closes and the pty disappears. Returns once done.
  void hangUp();
  // Plugs a new cable in: a fresh pty, the link repointed, the peer's own hang-up cleared by the caller.
  Status replug();

 private:
  enum class Request { None, HangUp, Replug };
  PtyDeviceHost(SerialPeer& peer, Clock& clock, std::string link_path);

  Status openPty();  // mutex_ held
  void closePty();   // mutex_ held
  void run(std::stop_token stop);
  void serveOnce(int timeout_ms);
  void request(Request r);

  SerialPeer& peer_;
  Clock& clock_;
  std::string link_path_;
  mutable std::mutex mutex_;
  std::condition_variable done_;
  Request request_ = Request::None;
  Status request_status_;
  UniqueFd master_;
  UniqueFd slave_;  // kept open so the master never reads EIO before a backend opens the pty
  UniqueFd wake_;   // eventfd: requests interrupt poll()
  std::string pty_path_;
  std::string pending_out_;
  std::jthread thread_;
};

}  // namespace mvhsi::drivers::transport
