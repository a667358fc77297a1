// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/aravis_stream.h"

#include <arpa/inet.h>
#include <fmt/format.h>
#include <linux/if_ether.h>
#include <sys/socket.h>
#include <unistd.h>

#include "drivers/frame_camera/aravis_error.h"

namespace mvhsi::drivers::aravis {

std::string_view toString(ArvBufferStatus status) {
  switch (status) {
    case ARV_BUFFER_STATUS_UNKNOWN:
      return "unknown";
    case ARV_BUFFER_STATUS_SUCCESS:
      return "success";
    case ARV_BUFFER_STATUS_CLEARED:
      return "cleared";
    case ARV_BUFFER_STATUS_TIMEOUT:
      return "timeout";
    case ARV_BUFFER_STATUS_MISSING_PACKETS:
      return "missing packets";
    case ARV_BUFFER_STATUS_WRONG_PACKET_ID:
      return "wrong packet id";
    case ARV_BUFFER_STATUS_SIZE_MISMATCH:
      return "size mismatch";
    case ARV_BUFFER_STATUS_FILLING:
      return "filling";
    case ARV_BUFFER_STATUS_ABORTED:
      return "aborted";
  }
  return "?";
}

namespace {
constexpr size_t kSocketBufferFloor = size_t(1) << 20;
}  // namespace

bool packetSocketAllowed() {
  // The same call Aravis' packet-socket receive thread makes; it fails with EPERM without CAP_NET_RAW.
  const int fd = ::socket(AF_PACKET, SOCK_RAW, htons(ETH_P_ALL));
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

StreamCounters operator-(const StreamCounters& a, const StreamCounters& b) {
  auto d = [](uint64_t x, uint64_t y) { return x >= y ? x - y : 0; };
  StreamCounters c;
  c.completed_buffers = d(a.completed_buffers, b.completed_buffers);
  c.failures = d(a.failures, b.failures);
  c.underruns = d(a.underruns, b.underruns);
  c.timeouts = d(a.timeouts, b.timeouts);
  c.missing_frames = d(a.missing_frames, b.missing_frames);
  c.received_packets = d(a.received_packets, b.received_packets);
  c.missing_packets = d(a.missing_packets, b.missing_packets);
  c.resend_requests = d(a.resend_requests, b.resend_requests);
  c.resent_packets = d(a.resent_packets, b.resent_packets);
  c.transferred_bytes = d(a.transferred_bytes, b.transferred_bytes);
  return c;
}

StatusOr<size_t> payloadBytes(Session& session) {
  GErrorSlot error;
  const size_t payload = arv_camera_get_payload(session.camera(), error.out());
  MVHSI_RETURN_IF_ERROR(statusFrom(error, "reading the payload size"));
  return payload;
}

StatusOr<int> setPacketSize(Session& session, int packet_size) {
  if (session.transport() != Transport::GigEVision) return 0;
  ArvCamera* cam = session.camera();
  GErrorSlot error;
  if (packet_size > 0) {
    arv_camera_gv_set_packet_size(cam, packet_size, error.out());
    MVHSI_RETURN_IF_ERROR(
        statusFrom(error, fmt::format("setting the GVSP packet size to {} bytes", packet_size)));
  } else {
    arv_camera_gv_auto_packet_size(cam, error.out());
    MVHSI_RETURN_IF_ERROR(statusFrom(error, "negotiating the GVSP packet size"));
  }
  const int in_use = int(arv_camera_gv_get_packet_size(cam, error.out()));
  MVHSI_RETURN_IF_ERROR(statusFrom(error, "reading the GVSP packet size"));
  return in_use;
}

StatusOr<std::unique_ptr<Stream>> Stream::create(Session& session, const StreamOptions& options) {
  if (options.buffer_count < 1)
    return absl::InvalidArgumentError(fmt::format("buffer count must be ≥ 1, got {}", options.buffer_count));
  std::unique_ptr<Stream> s(new Stream());
  ArvCamera* cam = session.camera();
  s->gv_ = session.transport() == Transport::GigEVision;
  if (s->gv_) {
    s->packet_socket_ = options.packet_socket == PacketSocket::On ||
                        (options.packet_socket == PacketSocket::Auto && packetSocketAllowed());
    arv_camera_gv_set_stream_options(
        cam, s->packet_socket_ ? ARV_GV_STREAM_OPTION_NONE : ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
  }
  MVHSI_ASSIGN_OR_RETURN(s->payload_, aravis::payloadBytes(session));
  GErrorSlot error;
  s->stream_.reset(arv_camera_create_stream(cam, nullptr, nullptr, error.out()));
  if (!s->stream_) {
    Status st = statusFrom(error, "creating the stream");
    return st.ok() ? absl::UnavailableError("creating the stream failed (Aravis gave no reason)") : st;
  }
  if (s->gv_) {
    // AUTO sizes the kernel's receive buffer to one payload: right for full frames, but a small ROI's
    // payload is below the kernel's default and a busy host then drops its packets; those get a fixed floor.
    const bool small = s->payload_ < kSocketBufferFloor;
    g_object_set(
        s->stream_.get(), "socket-buffer",
        small ? ARV_GV_STREAM_SOCKET_BUFFER_FIXED : ARV_GV_STREAM_SOCKET_BUFFER_AUTO, "socket-buffer-size",
        small ? int(kSocketBufferFloor) : 0, "packet-resend",
        options.packet_resend ? ARV_GV_STREAM_PACKET_RESEND_ALWAYS : ARV_GV_STREAM_PACKET_RESEND_NEVER,
        nullptr);
    if (options.packet_timeout_us > 0)
      g_object_set(s->stream_.get(), "packet-timeout", guint(options.packet_timeout_us), nullptr);
    if (options.frame_retention_us > 0)
      g_object_set(s->stream_.get(), "frame-retention", guint(options.frame_retention_us), nullptr);
  }
  for (int i = 0; i < options.buffer_count; ++i)
    arv_stream_push_buffer(s->stream_.get(), arv_buffer_new_allocate(s->payload_));
  s->buffer_count_ = options.buffer_count;
  return s;
}

void Stream::drain() {
  while (ArvBuffer* buffer = arv_stream_try_pop_buffer(stream_.get()))
    arv_stream_push_buffer(stream_.get(), buffer);
}

Stream::~Stream() = default;

std::optional<ReceivedBuffer> Stream::pop(std::chrono::microseconds slice) {
  ArvBuffer* buffer =
      arv_stream_timeout_pop_buffer(stream_.get(), guint64(std::max<int64_t>(0, slice.count())));
  if (buffer == nullptr) return std::nullopt;
  ReceivedBuffer out;
  out.status = arv_buffer_get_status(buffer);
  out.block_id = arv_buffer_get_frame_id(buffer);
  out.device_timestamp_ns = arv_buffer_get_timestamp(buffer);
  out.host_timestamp_ns = arv_buffer_get_system_timestamp(buffer);
  if (out.status == ARV_BUFFER_STATUS_SUCCESS) {
    const uint32_t code = uint32_t(arv_buffer_get_image_pixel_format(buffer));
    const auto format = monoFormatFromCode(code);
    if (!format) {
      out.decode_error = absl::FailedPreconditionError(
          fmt::format("frame has pixel format 0x{:08x}, not a monochrome format this backend reads", code));
    } else {
      size_t size = 0;
      const void* data = arv_buffer_get_image_data(buffer, &size);
      gint x_padding = 0, y_padding = 0;
      arv_buffer_get_image_padding(buffer, &x_padding, &y_padding);
      const int width = arv_buffer_get_image_width(buffer);
      auto pixels = unpackMono(*format, data, size, width, arv_buffer_get_image_height(buffer),
                               lineBytes(*format, width) + size_t(std::max(0, x_padding)));
      if (pixels.ok()) {
        out.pixels = std::move(*pixels);
        out.bit_depth = significantBits(*format);
      } else {
        out.decode_error = pixels.status();
      }
    }
  }
  arv_stream_push_buffer(stream_.get(), buffer);
  return out;
}

StreamCounters Stream::counters() const {
  StreamCounters c;
  ArvStream* s = stream_.get();
  arv_stream_get_statistics(s, &c.completed_buffers, &c.failures, &c.underruns);
  if (!gv_) return c;
  // Names from ArvGvStream's declared infos (arvgvstream.c, Aravis 0.8.26).
  c.timeouts = arv_stream_get_info_uint64_by_name(s, "n_timeouts");
  c.missing_frames = arv_stream_get_info_uint64_by_name(s, "n_missing_frames");
  c.received_packets = arv_stream_get_info_uint64_by_name(s, "n_received_packets");
  c.missing_packets = arv_stream_get_info_uint64_by_name(s, "n_missing_packets");
  c.resend_requests = arv_stream_get_info_uint64_by_name(s, "n_resend_requests");
  c.resent_packets = arv_stream_get_info_uint64_by_name(s, "n_resent_packets");
  c.transferred_bytes = arv_stream_get_info_uint64_by_name(s, "n_transferred_bytes");
  return c;
}

}  // namespace mvhsi::drivers::aravis
