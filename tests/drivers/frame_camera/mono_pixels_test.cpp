// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/mono_pixels.h"

#include <gtest/gtest.h>

namespace mvhsi::drivers {
namespace {

TEST(MonoPixels, Mono16IsLittleEndian) {
  const uint8_t data[] = {0x34, 0x12, 0xff, 0xff};
  auto m = unpackMono(MonoFormat::Mono16, data, sizeof data, 2, 1);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->type(), CV_16UC1);
  EXPECT_EQ(m->at<uint16_t>(0, 0), 0x1234);
  EXPECT_EQ(m->at<uint16_t>(0, 1), 0xffff);
}

TEST(MonoPixels, Mono8KeepsItsScale) {
  const uint8_t data[] = {0, 127, 255};
  auto m = unpackMono(MonoFormat::Mono8, data, sizeof data, 3, 1);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->at<uint16_t>(0, 2), 255);
  EXPECT_EQ(significantBits(MonoFormat::Mono8), 8);
}

// GigE Vision Mono12Packed: byte 0 = p0[11:4], byte 1 = p1[3:0] << 4 | p0[3:0], byte 2 = p1[11:4].
TEST(MonoPixels, Mono12PackedGigEVisionLayout) {
  const uint16_t p0 = 0xabc, p1 = 0x123;
  const uint8_t data[] = {uint8_t(p0 >> 4), uint8_t(((p1 & 0xf) << 4) | (p0 & 0xf)), uint8_t(p1 >> 4)};
  auto m = unpackMono(MonoFormat::Mono12Packed, data, sizeof data, 2, 1);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->at<uint16_t>(0, 0), p0);
  EXPECT_EQ(m->at<uint16_t>(0, 1), p1);
}

// PFNC Mono12p: bits packed least significant first: p0 in bits 0..11, p1 in bits 12..23.
TEST(MonoPixels, Mono12pPfncLayout) {
  const uint32_t p0 = 0xabc, p1 = 0x123, bits = p0 | (p1 << 12);
  const uint8_t data[] = {uint8_t(bits), uint8_t(bits >> 8), uint8_t(bits >> 16)};
  auto m = unpackMono(MonoFormat::Mono12p, data, sizeof data, 2, 1);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->at<uint16_t>(0, 0), p0);
  EXPECT_EQ(m->at<uint16_t>(0, 1), p1);
}

TEST(MonoPixels, OddWidthPackedLineAndPadding) {
  // 3 pixels of Mono12p take 5 bytes (36 bits → 4.5 bytes); 2 bytes of line padding follow.
  EXPECT_EQ(lineBytes(MonoFormat::Mono12p, 3), 5u);
  const uint64_t bits = 0x001ULL | (0x002ULL << 12) | (0xfffULL << 24);
  std::vector<uint8_t> data;
  for (int line = 0; line < 2; ++line) {
    for (int i = 0; i < 5; ++i) data.push_back(uint8_t(bits >> (8 * i)));
    data.push_back(0xee), data.push_back(0xee);
  }
  auto m = unpackMono(MonoFormat::Mono12p, data.data(), data.size(), 3, 2, 7);
  ASSERT_TRUE(m.ok()) << m.status();
  for (int y = 0; y < 2; ++y) {
    EXPECT_EQ(m->at<uint16_t>(y, 0), 1);
    EXPECT_EQ(m->at<uint16_t>(y, 1), 2);
    EXPECT_EQ(m->at<uint16_t>(y, 2), 0xfff);
  }
}

TEST(MonoPixels, YuyvKeepsTheLuma) {
  const uint8_t data[] = {10, 128, 20, 128, 30, 90, 40, 200};
  auto m = unpackMono(MonoFormat::Yuv422_8, data, sizeof data, 4, 1);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->at<uint16_t>(0, 0), 10);
  EXPECT_EQ(m->at<uint16_t>(0, 3), 40);
}

TEST(MonoPixels, AStrideShorterThanALineIsRefused) {
  const uint8_t data[8] = {};
  EXPECT_EQ(unpackMono(MonoFormat::Mono16, data, sizeof data, 2, 2, 3).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(MonoPixels, TruncatedBufferIsDataLoss) {
  const uint8_t data[6] = {};
  auto m = unpackMono(MonoFormat::Mono16, data, sizeof data, 2, 2);
  EXPECT_EQ(m.status().code(), absl::StatusCode::kDataLoss);
}

TEST(MonoPixels, FormatsForEachDepthAndCodes) {
  EXPECT_EQ(monoFormatsFor(16), std::vector<MonoFormat>{MonoFormat::Mono16});
  EXPECT_EQ(monoFormatsFor(12).front(), MonoFormat::Mono12);  // unpacked before packed
  EXPECT_TRUE(monoFormatsFor(10).empty());
  EXPECT_EQ(monoFormatFromCode(0x01100007u), MonoFormat::Mono16);
  EXPECT_EQ(monoFormatFromCode(0x02180014u), std::nullopt);  // RGB8
}

}  // namespace
}  // namespace mvhsi::drivers
