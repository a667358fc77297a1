// SPDX-License-Identifier: Apache-2.0
// Caps on the server-streaming calls open at once, in total and per client, so that a flood of watch or
// preview streams cannot take the descriptors, memory and threads a capture needs. A client is its
// principal (token name or certificate subject) or, without authentication, its host. A stream holds its
// slot until the stream object is deleted; an over-limit call is refused with RESOURCE_EXHAUSTED.
#pragma once

#include <grpcpp/grpcpp.h>

#include <map>
#include <mutex>
#include <string>

#include "core/base/status.h"
#include "daemon/auth/identity.h"
#include "daemon/config/daemon_config.h"

namespace mvhsi::daemon {

class StreamLimits {
 public:
  class Slot {
   public:
    Slot() = default;
    Slot(Slot&& o) noexcept : owner_(std::exchange(o.owner_, nullptr)), client_(std::move(o.client_)) {}
    Slot& operator=(Slot&& o) noexcept;
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;
    ~Slot();

   private:
    friend class StreamLimits;
    Slot(StreamLimits* owner, std::string client) : owner_(owner), client_(std::move(client)) {}
    StreamLimits* owner_ = nullptr;
    std::string client_;
  };

  StreamLimits(int max_total, int max_per_client) : max_total_(max_total), max_per_client_(max_per_client) {}

  StatusOr<Slot> acquire(const std::string& client);
  int open() const;
  int openBy(const std::string& client) const;

 private:
  void release(const std::string& client);

  const int max_total_, max_per_client_;
  mutable std::mutex mutex_;
  int total_ = 0;
  std::map<std::string, int> per_client_;
};

// What a streaming handler asks before it creates its stream.
class StreamGate {
 public:
  StreamGate(StreamLimits& limits, const Identifier& identifier) : limits_(limits), identifier_(identifier) {}
  StatusOr<StreamLimits::Slot> admit(const grpc::ServerContextBase& ctx) const;
  // The client a call counts against: "tech-07", "CN=…", or "host 10.1.2.3".
  std::string clientOf(const grpc::ServerContextBase& ctx) const;

 private:
  StreamLimits& limits_;
  const Identifier& identifier_;
};

// Descriptors the server may take with every stream on its own connection (max_streams), the unary calls'
// connections beside them and what the rig and a capture need (kDescriptorReserve). Raises the soft
// RLIMIT_NOFILE up to the hard one when it is lower; FailedPrecondition, saying which limit to change
// (LimitNOFILE= in systemd/mvhsid.service, or server.max_streams), when even the hard limit is too low.
inline constexpr int kDescriptorReserve = 256;
int descriptorsNeeded(const ServerConfig& config);
Status ensureDescriptors(const ServerConfig& config);

// Streams derive from it: the slot is released when the stream is deleted.
class HoldsStreamSlot {
 public:
  void holdSlot(StreamLimits::Slot slot) { slot_ = std::move(slot); }

 private:
  StreamLimits::Slot slot_;
};

}  // namespace mvhsi::daemon
