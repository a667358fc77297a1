// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/mono_pixels.h"

#include <fmt/format.h>

namespace mvhsi::drivers {

std::optional<MonoFormat> monoFormatFromCode(uint32_t code) {
  for (MonoFormat f : {MonoFormat::Mono8, MonoFormat::Mono12, MonoFormat::Mono12Packed, MonoFormat::Mono12p,
                       MonoFormat::Mono16, MonoFormat::Yuv422_8})
    if (uint32_t(f) == code) return f;
  return std::nullopt;
}

std::string_view monoFormatName(MonoFormat format) {
  switch (format) {
    case MonoFormat::Mono8:
      return "Mono8";
    case MonoFormat::Mono12:
      return "Mono12";
    case MonoFormat::Mono12Packed:
      return "Mono12Packed";
    case MonoFormat::Mono12p:
      return "Mono12p";
    case MonoFormat::Mono16:
      return "Mono16";
    case MonoFormat::Yuv422_8:
      return "YUV422_8";
  }
  return "?";
}

int significantBits(MonoFormat format) {
  switch (format) {
    case MonoFormat::Mono8:
    case MonoFormat::Yuv422_8:
      return 8;
    case MonoFormat::Mono12:
    case MonoFormat::Mono12Packed:
    case MonoFormat::Mono12p:
      return 12;
    case MonoFormat::Mono16:
      return 16;
  }
  return 16;
}

std::vector<MonoFormat> monoFormatsFor(int bit_depth) {
  switch (bit_depth) {
    case 8:
      return {MonoFormat::Mono8};
    case 12:
      return {MonoFormat::Mono12, MonoFormat::Mono12p, MonoFormat::Mono12Packed};
    case 16:
      return {MonoFormat::Mono16};
  }
  return {};
}

size_t lineBytes(MonoFormat format, int width) {
  switch (format) {
    case MonoFormat::Mono8:
      return size_t(width);
    case MonoFormat::Mono12:
    case MonoFormat::Mono16:
    case MonoFormat::Yuv422_8:
      return 2 * size_t(width);
    case MonoFormat::Mono12Packed:
    case MonoFormat::Mono12p:
      return (size_t(width) * 12 + 7) / 8;
  }
  return 0;
}

namespace {

void unpackLine(MonoFormat format, const uint8_t* in, uint16_t* out, int width) {
  switch (format) {
    case MonoFormat::Mono8:
      for (int x = 0; x < width; ++x) out[x] = in[x];
      return;
    case MonoFormat::Yuv422_8:
      for (int x = 0; x < width; ++x) out[x] = in[2 * x];
      return;
    case MonoFormat::Mono12:
    case MonoFormat::Mono16:
      // Little-endian words, read byte by byte so the host's byte order does not matter.
      for (int x = 0; x < width; ++x) out[x] = uint16_t(in[2 * x] | (in[2 * x + 1] << 8));
      return;
    case MonoFormat::Mono12Packed:
      for (int x = 0; x < width; x += 2) {
        const uint8_t* b = in + 3 * (x / 2);
        out[x] = uint16_t((b[0] << 4) | (b[1] & 0x0f));
        if (x + 1 < width) out[x + 1] = uint16_t((b[2] << 4) | (b[1] >> 4));
      }
      return;
    case MonoFormat::Mono12p:
      for (int x = 0; x < width; x += 2) {
        const uint8_t* b = in + 3 * (x / 2);
        out[x] = uint16_t(b[0] | ((b[1] & 0x0f) << 8));
        if (x + 1 < width) out[x + 1] = uint16_t((b[1] >> 4) | (b[2] << 4));
      }
      return;
  }
}

}  // namespace

StatusOr<cv::Mat> unpackMono(MonoFormat format, const void* data, size_t size, int width, int height,
                             size_t stride) {
  if (width <= 0 || height <= 0)
    return absl::InvalidArgumentError(fmt::format("image size {}x{} is empty", width, height));
  const size_t line = lineBytes(format, width);
  if (stride == 0) stride = line;
  if (stride < line)
    return absl::InvalidArgumentError(fmt::format("{} lines of {} pixels need {} bytes, the stride is {}",
                                                  monoFormatName(format), width, line, stride));
  // The last line needs no padding after it.
  const size_t needed = stride * size_t(height - 1) + line;
  if (data == nullptr || size < needed)
    return absl::DataLossError(fmt::format("{} image {}x{} needs {} bytes, the buffer holds {}",
                                           monoFormatName(format), width, height, needed, size));
  cv::Mat out(height, width, CV_16UC1);
  const auto* bytes = static_cast<const uint8_t*>(data);
  for (int y = 0; y < height; ++y)
    unpackLine(format, bytes + stride * size_t(y), out.ptr<uint16_t>(y), width);
  return out;
}

}  // namespace mvhsi::drivers
