// SPDX-License-Identifier: Apache-2.0
// Monochrome GenICam pixel formats (PFNC codes, as Aravis reports them) → CV_16UC1 at the native value
// scale. Frames keep the camera's values: Mono12 stays < 4096 with bit_depth 12, Mono8 < 256 with 8.
#pragma once

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string_view>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::drivers::aravis {

// Values of the PFNC / GigE Vision pixel format codes (ArvPixelFormat).
enum class MonoFormat : uint32_t {
  Mono8 = 0x01080001u,
  Mono12 = 0x01100005u,  // 12 bits in the low bits of a little-endian 16-bit word
  Mono12Packed =
      0x010c0006u,        // GigE Vision: 2 pixels in 3 bytes, high bytes outside, low nibbles in the middle
  Mono12p = 0x010c0047u,  // PFNC: 2 pixels in 3 bytes, least significant bit first
  Mono16 = 0x01100007u,   // little-endian 16-bit words
};

std::optional<MonoFormat> monoFormatFromCode(uint32_t code);
std::string_view monoFormatName(MonoFormat format);  // the GenICam PixelFormat entry: "Mono12Packed"
int significantBits(MonoFormat format);              // 8, 12 or 16

// The PixelFormat entries to try for `bit_depth`, in order of preference (unpacked before packed).
std::vector<MonoFormat> monoFormatsFor(int bit_depth);

// Bytes of one line of `width` pixels without padding.
size_t lineBytes(MonoFormat format, int width);

// Unpacks `height` lines of `width` pixels; each line is lineBytes() + `line_padding` bytes. DataLoss when
// `size` is too small for the image (a truncated transfer).
StatusOr<cv::Mat> unpackMono(MonoFormat format, const void* data, size_t size, int width, int height,
                             size_t line_padding = 0);

}  // namespace mvhsi::drivers::aravis
