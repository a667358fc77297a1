// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/stream_limits.h"

#include <sys/resource.h>

namespace mvhsi::daemon {

StreamLimits::Slot& StreamLimits::Slot::operator=(Slot&& o) noexcept {
  if (this != &o) {
    if (owner_) owner_->release(client_);
    owner_ = std::exchange(o.owner_, nullptr);
    client_ = std::move(o.client_);
  }
  return *this;
}

StreamLimits::Slot::~Slot() {
  if (owner_) owner_->release(client_);
}

StatusOr<StreamLimits::Slot> StreamLimits::acquire(const std::string& client) {
  std::lock_guard lock(mutex_);
  if (total_ >= max_total_)
    return absl::ResourceExhaustedError(fmt::format(
        "mvhsid already serves {} streams, its limit (server.max_streams); close some watch, preview or "
        "download streams and try again",
        total_));
  int& mine = per_client_[client];
  if (mine >= max_per_client_)
    return absl::ResourceExhaustedError(fmt::format(
        "{} already has {} open streams, the limit per client (server.max_streams_per_client); close some "
        "and try again",
        client, mine));
  ++mine;
  ++total_;
  return Slot(this, client);
}

void StreamLimits::release(const std::string& client) {
  std::lock_guard lock(mutex_);
  --total_;
  auto it = per_client_.find(client);
  if (it != per_client_.end() && --it->second <= 0) per_client_.erase(it);
}

int StreamLimits::open() const {
  std::lock_guard lock(mutex_);
  return total_;
}

int StreamLimits::openBy(const std::string& client) const {
  std::lock_guard lock(mutex_);
  auto it = per_client_.find(client);
  return it == per_client_.end() ? 0 : it->second;
}

std::string StreamGate::clientOf(const grpc::ServerContextBase& ctx) const {
  const Identity who = identifier_.of(ctx);
  if (!who.principal.empty()) return "'" + who.principal + "'";
  return "host " + peerHost(ctx.peer());
}

StatusOr<StreamLimits::Slot> StreamGate::admit(const grpc::ServerContextBase& ctx) const {
  return limits_.acquire(clientOf(ctx));
}

int descriptorsNeeded(const ServerConfig& c) { return c.max_streams + 64 + kDescriptorReserve; }

Status ensureDescriptors(const ServerConfig& c) {
  rlimit lim{};
  if (::getrlimit(RLIMIT_NOFILE, &lim) != 0) return OkStatus();  // nothing known, nothing to check
  const rlim_t needed = rlim_t(descriptorsNeeded(c));
  if (lim.rlim_cur != RLIM_INFINITY && lim.rlim_cur < needed) {
    rlimit raised = lim;
    raised.rlim_cur = lim.rlim_max == RLIM_INFINITY ? needed : std::min(needed, lim.rlim_max);
    if (::setrlimit(RLIMIT_NOFILE, &raised) == 0) lim = raised;
  }
  if (lim.rlim_cur != RLIM_INFINITY && lim.rlim_cur < needed)
    return absl::FailedPreconditionError(fmt::format(
        "mvhsid may open {} descriptors (RLIMIT_NOFILE) but needs {}: server.max_streams {} streams, each "
        "possibly on its own connection, 64 for unary calls and {} for the rig and a capture's files; raise "
        "LimitNOFILE= (systemd/mvhsid.service) or `ulimit -n`, or lower server.max_streams",
        uint64_t(lim.rlim_cur), uint64_t(needed), c.max_streams, kDescriptorReserve));
  return OkStatus();
}

}  // namespace mvhsi::daemon
