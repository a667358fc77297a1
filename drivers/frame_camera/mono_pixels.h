// SPDX-License-Identifier: Apache-2.0
// Monochrome pixel layouts → CV_16UC1 at the native value scale, for every frame-camera backend: the
// GenICam / PFNC formats (codes as Aravis reports them) and the V4L2 ones they match (Y16 = Mono16,
// Y12 = Mono12, GREY = Mono8; YUYV = YUV422_8, of which the luma is kept). Frames keep the camera's values:
// Mono12 stays < 4096 with bit_depth 12, Mono8 < 256 with 8.
#pragma once

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string_view>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::drivers {

// Values of the PFNC / GigE Vision pixel format codes (ArvPixelFormat).
enum class MonoFormat : uint32_t {
  Mono8 = 0x01080001u,
  Mono12 = 0x01100005u,  // 12 bits in the low bits of a little-endian 16-bit word
  Mono12Packed =
      0x010c0006u,         // GigE Vision: 2 pixels in 3 bytes, high bytes outside, low nibbles in the middle
  Mono12p = 0x010c0047u,   // PFNC: 2 pixels in 3 bytes, least significant bit first
  Mono16 = 0x01100007u,    // little-endian 16-bit words
  Yuv422_8 = 0x02100032u,  // Y0 U Y1 V bytes (V4L2 YUYV): the luma is the image
};

std::optional<MonoFormat> monoFormatFromCode(uint32_t code);
std::string_view monoFormatName(MonoFormat format);  // the GenICam PixelFormat entry: "Mono12Packed"
int significantBits(MonoFormat format);              // 8, 12 or 16 (8 for the luma of YUV422_8)

// The GenICam PixelFormat entries to try for `bit_depth`, in order of preference (unpacked before packed).
std::vector<MonoFormat> monoFormatsFor(int bit_depth);

// Bytes of one line of `width` pixels without padding.
size_t lineBytes(MonoFormat format, int width);

// Unpacks `height` lines of `width` pixels, `stride` bytes apart (0: lineBytes(), no padding).
// InvalidArgument for a stride shorter than a line, DataLoss when `size` is too small for the image (a
// truncated transfer).
StatusOr<cv::Mat> unpackMono(MonoFormat format, const void* data, size_t size, int width, int height,
                             size_t stride = 0);

}  // namespace mvhsi::drivers
