// SPDX-License-Identifier: Apache-2.0
// An Aravis stream with its buffer pool. Aravis' receive thread fills the buffers; pop() takes the next one
// from its (thread-safe) output queue in short slices so a caller can stop waiting at once, copies the image
// out and gives the buffer back. GigE Vision: the packet socket (AF_PACKET, needs CAP_NET_RAW) is used only
// when the process may open one; otherwise the plain UDP socket, with the socket buffer sized to the payload
// (socket-buffer AUTO, at least 1 MiB) so a frame's burst of packets is not dropped by the kernel (which
// caps the size at net.core.rmem_max).
#pragma once

#include <arv.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "core/base/status.h"
#include "drivers/frame_camera/aravis_glib.h"
#include "drivers/frame_camera/aravis_session.h"
#include "drivers/frame_camera/mono_pixels.h"

namespace mvhsi::drivers::aravis {

enum class PacketSocket { Auto, On, Off };

struct StreamOptions {
  int buffer_count = 8;
  int packet_size =
      0;  // GVSP packet bytes; 0 = negotiate the largest the path carries (Aravis' test packets)
  PacketSocket packet_socket = PacketSocket::Auto;
  bool packet_resend = true;   // ask the camera to resend missing packets (GigE Vision)
  int packet_timeout_us = 0;   // 0 = Aravis' default (time before a missing packet is requested)
  int frame_retention_us = 0;  // 0 = Aravis' default (time an incomplete frame is kept)
};

// Aravis' counters for this stream, since it was created.
struct StreamCounters {
  uint64_t completed_buffers = 0;
  uint64_t failures = 0;   // buffers that arrived damaged (missing packets, timeout, size mismatch)
  uint64_t underruns = 0;  // frames dropped because no buffer was free
  uint64_t timeouts = 0;
  uint64_t missing_frames = 0;  // block ids never seen
  uint64_t received_packets = 0;
  uint64_t missing_packets = 0;
  uint64_t resend_requests = 0;
  uint64_t resent_packets = 0;
  uint64_t transferred_bytes = 0;
};

// Counter by counter, `a` − `b` (the counters of one acquisition on a stream that served several).
StreamCounters operator-(const StreamCounters& a, const StreamCounters& b);

// One buffer as it came off the stream; `pixels` is empty unless status is SUCCESS.
struct ReceivedBuffer {
  ArvBufferStatus status = ARV_BUFFER_STATUS_UNKNOWN;
  uint64_t block_id = 0;
  uint64_t device_timestamp_ns = 0;  // the camera's clock (GigE Vision: ticks converted to ns)
  uint64_t host_timestamp_ns = 0;    // host wall clock when the buffer completed (Aravis' system timestamp)
  cv::Mat pixels;                    // CV_16UC1
  int bit_depth = 0;
  Status decode_error;  // the image could not be unpacked (a format this backend cannot read)
};

std::string_view toString(ArvBufferStatus status);

// True when this process may open an AF_PACKET socket (root or CAP_NET_RAW), as Aravis' packet socket
// receive path needs.
bool packetSocketAllowed();

// The bytes one frame needs with the camera's current settings (GenICam PayloadSize).
StatusOr<size_t> payloadBytes(Session& session);

// Sets the GigE Vision stream packet size (no-op on other transports); returns the size in use. Done once at
// open: negotiation sends test packets, which takes a moment on a real network.
StatusOr<int> setPacketSize(Session& session, int packet_size);

class Stream {
 public:
  // The camera must be configured (payload size fixed) and not acquiring.
  static StatusOr<std::unique_ptr<Stream>> create(Session& session, const StreamOptions& options);
  ~Stream();
  Stream(const Stream&) = delete;
  Stream& operator=(const Stream&) = delete;

  // The next buffer, waiting at most `slice`; nullopt when none arrived. Thread-safe against statistics().
  std::optional<ReceivedBuffer> pop(std::chrono::microseconds slice);

  // Gives back every buffer that completed since the last pop (frames from before an acquisition started).
  void drain();

  StreamCounters counters() const;
  bool usesPacketSocket() const { return packet_socket_; }
  size_t payloadBytes() const { return payload_; }
  int bufferCount() const { return buffer_count_; }

 private:
  Stream() = default;
  GObjectPtr<ArvStream> stream_;
  size_t payload_ = 0;
  int buffer_count_ = 0;
  bool packet_socket_ = false;
  bool gv_ = false;
};

}  // namespace mvhsi::drivers::aravis
