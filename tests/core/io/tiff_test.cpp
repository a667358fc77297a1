// SPDX-License-Identifier: Apache-2.0
// The one TIFF codec: every layout the project writes round-trips bit-exactly, other readers agree on the
// files, metadata tags survive, errors name the file and nothing is printed by libtiff.
#include "core/io/tiff.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "core/base/atomic_file.h"

namespace mvhsi::io {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class TiffTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("mvhsi_tiff_{}", ::getpid());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

double maxDiff(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

// Odd sizes, so strips end mid-way.
cv::Mat pattern(int type, int rows = 37, int cols = 53) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(5);
  const int depth = CV_MAT_DEPTH(type);
  rng.fill(m, cv::RNG::UNIFORM, 0, depth == CV_16U ? 65535 : depth == CV_8U ? 255 : 1000);
  return m;
}

TEST_F(TiffTest, ColourRoundTripAndOpenCvAgreeOnChannelOrder) {
  cv::Mat img(37, 53, CV_8UC3);
  cv::randu(img, 0, 256);
  for (auto c : {TiffCompression::kNone, TiffCompression::kLzw, TiffCompression::kDeflate}) {
    ASSERT_TRUE(writeTiff(dir_ / "c.tiff", img, {c, "test"}).ok());
    auto r = readTiff(dir_ / "c.tiff");
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(maxDiff(*r, img), 0.0);
    // An independent reader sees the same B,G,R image, so the file really holds RGB.
    cv::Mat cv_read = cv::imread((dir_ / "c.tiff").string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(cv_read.empty());
    EXPECT_EQ(maxDiff(cv_read, img), 0.0);
  }
}

TEST_F(TiffTest, FloatDepthMapKeepsNaN) {
  cv::Mat depth(40, 50, CV_32F);
  cv::randu(depth, 150.0, 190.0);
  depth.at<float>(3, 4) = NAN;
  ASSERT_TRUE(writeTiff(dir_ / "d.tiff", depth, {TiffCompression::kDeflate, "depth mm"}).ok());
  auto r = readTiff(dir_ / "d.tiff");
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->type(), CV_32F);
  EXPECT_TRUE(std::isnan(r->at<float>(3, 4)));
  r->at<float>(3, 4) = 0;
  depth.at<float>(3, 4) = 0;
  EXPECT_EQ(maxDiff(*r, depth), 0.0);
}

// A float page kept to N mantissa bits reads back within 2^-(N+1) of each value (NaN and ±Inf unchanged),
// OpenCV reads the same values, and a noisy map gets smaller; 0 bits is lossless.
TEST_F(TiffTest, FloatPagesKeepTheMantissaBitsAskedFor) {
  cv::Mat map(64, 80, CV_32F);
  cv::RNG rng(7);
  rng.fill(map, cv::RNG::NORMAL, 0.7, 0.078);  // StO2 with the rig's per-pixel noise
  map.at<float>(0, 0) = NAN;
  map.at<float>(0, 1) = INFINITY;
  map.at<float>(0, 2) = -INFINITY;
  map.at<float>(0, 3) = std::numeric_limits<float>::max();
  map.at<float>(0, 4) = -1e-30f;
  map.at<float>(0, 5) = 0.0f;
  TiffWriteOptions exact{.compression = TiffCompression::kDeflate};
  TiffWriteOptions kept = exact;
  kept.float_mantissa_bits = 12;
  ASSERT_TRUE(writeTiff(dir_ / "exact.tiff", map, exact).ok());
  ASSERT_TRUE(writeTiff(dir_ / "kept.tiff", map, kept).ok());
  auto e = readTiff(dir_ / "exact.tiff");
  auto k = readTiff(dir_ / "kept.tiff");
  ASSERT_TRUE(e.ok() && k.ok());
  const cv::Mat cv_read = cv::imread((dir_ / "kept.tiff").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(cv_read.type(), CV_32F);
  EXPECT_EQ(std::memcmp(cv_read.data, k->data, map.total() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(e->data, map.data, map.total() * sizeof(float)), 0);
  const double bound = std::ldexp(1.0, -13);
  int changed = 0;
  for (int y = 0; y < map.rows; ++y)
    for (int x = 0; x < map.cols; ++x) {
      const float want = map.at<float>(y, x), got = k->at<float>(y, x);
      if (!std::isfinite(want)) {
        EXPECT_TRUE(std::isnan(want) ? std::isnan(got) : got == want) << x << "," << y;
        continue;
      }
      ASSERT_TRUE(std::isfinite(got)) << x << "," << y;
      // The largest float cannot round up: it is truncated (within 2^-N) rather than becoming +Inf.
      const double allowed = (x == 3 && y == 0 ? 2.0 : 1.0) * bound * std::abs(want);
      EXPECT_LE(std::abs(double(got) - want), allowed) << x << "," << y;
      changed += got != want;
    }
  EXPECT_GT(changed, map.total() / 2);
  EXPECT_EQ(k->at<float>(0, 5), 0.0f);
  EXPECT_LT(fs::file_size(dir_ / "kept.tiff"), 0.8 * fs::file_size(dir_ / "exact.tiff"));
}

TEST_F(TiffTest, ReadsTiffsWrittenByOpenCv) {
  cv::Mat img(64, 48, CV_8UC3);
  cv::randu(img, 0, 256);
  ASSERT_TRUE(cv::imwrite((dir_ / "o.tif").string(), img));
  auto r = readTiff(dir_ / "o.tif");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(maxDiff(*r, img), 0.0);
}

TEST_F(TiffTest, BadFilesGiveClearErrors) {
  EXPECT_EQ(readTiff(dir_ / "none.tiff").status().code(), absl::StatusCode::kNotFound);
  ASSERT_TRUE(writeFileAtomic(dir_ / "junk.tiff", "this is not a tiff").ok());
  auto junk = readTiff(dir_ / "junk.tiff");
  EXPECT_FALSE(junk.ok());
  EXPECT_NE(messageOf(junk.status()).find("junk.tiff"), std::string::npos);
  cv::Mat img(200, 300, CV_8UC3, cv::Scalar(1, 2, 3));
  ASSERT_TRUE(writeTiff(dir_ / "t.tiff", img).ok());
  auto bytes = readFile(dir_ / "t.tiff");
  ASSERT_TRUE(bytes.ok());
  ASSERT_TRUE(writeFileAtomic(dir_ / "cut.tiff", bytes->substr(0, bytes->size() / 2)).ok());
  EXPECT_FALSE(readTiff(dir_ / "cut.tiff").ok());
  EXPECT_EQ(readTiff(dir_ / "t.tiff", 3).status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(writeTiff(dir_ / "x.tiff", cv::Mat(4, 4, CV_32SC1)).code(), absl::StatusCode::kInvalidArgument);
}

// Every layout the project writes: capture frames (the daemon, in memory), maps and cubes (the core), renders
// and their ground truth (the simulated rig), with the options each uses.
struct Layout {
  const char* name;
  int type;
  TiffWriteOptions options;
};

class TiffLayoutTest : public TiffTest, public ::testing::WithParamInterface<Layout> {};

TEST_P(TiffLayoutTest, RoundTripsBitExactlyFromFilesAndMemory) {
  const Layout& l = GetParam();
  const cv::Mat img = pattern(l.type);
  ASSERT_TRUE(writeTiff(dir_ / "f.tiff", img, l.options).ok());
  const TiffReadOptions read{.channels = l.options.channels};
  auto back = readTiff(dir_ / "f.tiff", read);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->type(), l.type);
  EXPECT_EQ(maxDiff(*back, img), 0.0);
  auto bytes = encodeTiff(img, l.options);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_EQ(*bytes, readFile(dir_ / "f.tiff").value());  // a file holds exactly the encoded bytes
  auto decoded = decodeTiff(*bytes, nullptr, read);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(maxDiff(*decoded, img), 0.0);
}

const TiffWriteOptions kFrame{.compression = TiffCompression::kDeflate,
                              .software = "mvhsid test",
                              .datetime = "2026:01:02 03:04:05",
                              .rows_per_strip = 20};
const TiffWriteOptions kOldFrame{
    .software = "mvhsid test", .datetime = "2026:01:02 03:04:05", .rows_per_strip = 20};
const TiffWriteOptions kRender{.compression = TiffCompression::kDeflate,
                               .channels = TiffChannels::kData,
                               .software = "mvhsi sim",
                               .orientation_tag = false,
                               .rows_per_strip = 16,
                               .level = 4,
                               .predictor = TiffPredictor::kFloatingPoint};
const TiffWriteOptions kZstdFloat{.compression = TiffCompression::kZstd,
                                  .predictor = TiffPredictor::kFloatingPoint};

INSTANTIATE_TEST_SUITE_P(
    Tiff, TiffLayoutTest,
    ::testing::Values(
        Layout{"Rgb16", CV_16UC3, {}}, Layout{"Mono16Deflate", CV_16UC1, {TiffCompression::kDeflate}},
        Layout{"CcdFrame", CV_16UC1, kFrame}, Layout{"DslrStill", CV_8UC3, kFrame},
        Layout{"OldUncompressedFrame", CV_16UC1, kOldFrame},
        Layout{"FloatMap", CV_32FC1, {TiffCompression::kDeflate}},
        Layout{"FloatMapZstd", CV_32FC1, kZstdFloat}, Layout{"FrameZstd", CV_16UC1, {TiffCompression::kZstd}},
        Layout{"DslrStill16", CV_16UC3, kFrame}, Layout{"RgbaLzw", CV_8UC4, {TiffCompression::kLzw}},
        Layout{"Double", CV_64FC1, {TiffCompression::kDeflate}}, Layout{"PointMap", CV_32FC3, kRender},
        Layout{"UvMap", CV_32FC2, kRender}, Layout{"Ids", CV_8UC1, kRender},
        Layout{"Data16x4", CV_16UC4, kRender}),
    [](const ::testing::TestParamInfo<Layout>& p) { return p.param.name; });

TEST_F(TiffTest, DataChannelsAreStoredInMemoryOrder) {
  cv::Mat xyz(1, 1, CV_8UC3, cv::Scalar(10, 20, 30));
  auto data = encodeTiff(xyz, {.channels = TiffChannels::kData});
  auto colour = encodeTiff(xyz, {});  // B=10 G=20 R=30
  ASSERT_TRUE(data.ok() && colour.ok());
  // Uncompressed: libtiff writes the first strip right after the 8-byte header, before the directory.
  EXPECT_EQ(uint8_t((*colour)[8]), 30);
  EXPECT_EQ(uint8_t((*colour)[9]), 20);
  EXPECT_EQ(uint8_t((*colour)[10]), 10);
  EXPECT_EQ(uint8_t((*data)[8]), 10);
  EXPECT_EQ(uint8_t((*data)[10]), 30);
}

TEST_F(TiffTest, TagsSurvive) {
  TiffWriteOptions o{.description = "{\"band\":1}",
                     .software = "mvhsid test",
                     .datetime = "2026:01:02 03:04:05",
                     .significant_bits = 12};
  auto bytes = encodeTiff(pattern(CV_16UC1), o);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  TiffTags tags;
  ASSERT_TRUE(decodeTiff(*bytes, &tags).ok());
  EXPECT_EQ(tags.description, "{\"band\":1}");
  EXPECT_EQ(tags.software, "mvhsid test");
  EXPECT_EQ(tags.datetime, "2026:01:02 03:04:05");
  EXPECT_EQ(tags.significant_bits, 12);
  TiffTags none;
  ASSERT_TRUE(decodeTiff(encodeTiff(pattern(CV_8UC3), {.software = ""}).value(), &none).ok());
  EXPECT_EQ(none.software, "");
  EXPECT_EQ(none.significant_bits, 0);
}

TEST_F(TiffTest, PagesKeepTheirOwnDescriptions) {
  std::vector<TiffPage> pages = {
      {pattern(CV_16UC1), "{\"band\":0}"}, {pattern(CV_16UC1, 37, 53) * 2, ""}, {pattern(CV_32FC1), "map"}};
  ASSERT_TRUE(writeTiffPages(dir_ / "p.tiff", pages, {.description = "default"}).ok());
  EXPECT_EQ(tiffPageCount(dir_ / "p.tiff").value(), 3);
  auto back = readTiffPages(dir_ / "p.tiff");
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->size(), 3u);
  EXPECT_EQ((*back)[0].description, "{\"band\":0}");
  EXPECT_EQ((*back)[1].description, "default");
  EXPECT_EQ((*back)[2].description, "map");
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(maxDiff((*back)[i].image, pages[i].image), 0.0) << i;
  auto second = readTiff(dir_ / "p.tiff", 1);
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(maxDiff(*second, pages[1].image), 0.0);
}

TEST_F(TiffTest, OpenCvReadsCaptureFrames) {
  for (int type : {CV_16UC1, CV_8UC3, CV_16UC3}) {
    const cv::Mat img = pattern(type);
    ASSERT_TRUE(writeTiff(dir_ / "f.tiff", img, {.significant_bits = type == CV_16UC1 ? 12 : 0}).ok());
    cv::Mat read = cv::imread((dir_ / "f.tiff").string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(read.empty());
    EXPECT_EQ(read.type(), type);
    EXPECT_EQ(maxDiff(img, read), 0.0);
  }
}

// libtiff's messages go into the Status of the handle that caused them: nothing on stderr, nothing left over
// for the next file.
TEST_F(TiffTest, ErrorsBelongToTheirHandleAndAreNotPrinted) {
  auto bytes = encodeTiff(pattern(CV_16UC1), {});
  ASSERT_TRUE(bytes.ok());
  ::testing::internal::CaptureStderr();
  auto garbage = decodeTiff("not a tiff", nullptr, {}, "frame.tiff");
  auto truncated = decodeTiff(bytes->substr(0, bytes->size() / 2));
  auto good = decodeTiff(*bytes);
  const std::string printed = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(garbage.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(messageOf(garbage.status()), HasSubstr("frame.tiff: not a readable TIFF file"));
  EXPECT_FALSE(truncated.ok());
  ASSERT_TRUE(good.ok()) << good.status();
  EXPECT_EQ(printed, "");
}

// Sets the 32-bit value of `tag` in the first IFD of a little-endian classic TIFF (the encoder's output).
void patchTag(std::string& tiff, uint16_t tag, uint32_t value) {
  auto u16 = [&](size_t at) { return static_cast<uint16_t>(uint8_t(tiff[at]) | uint8_t(tiff[at + 1]) << 8); };
  const size_t ifd =
      uint8_t(tiff[4]) | uint8_t(tiff[5]) << 8 | uint8_t(tiff[6]) << 16 | uint32_t(uint8_t(tiff[7])) << 24;
  for (size_t i = 0, n = u16(ifd); i < n; ++i) {
    const size_t entry = ifd + 2 + 12 * i;
    if (u16(entry) != tag) continue;
    tiff[entry + 2] = 4;  // LONG
    for (int b = 0; b < 4; ++b) tiff[entry + 8 + b] = static_cast<char>(value >> (8 * b));
    return;
  }
  FAIL() << "tag " << tag << " not in the file";
}

// Found by fuzzing (tests/fuzz/corpus/tiff/regress-*): the 32-bit size fields were trusted, so a few bytes
// became a 7 GB allocation (or a negative cv::Mat size) before libtiff found the strips missing.
TEST_F(TiffTest, SizesBeyondTheReaderAreRefusedBeforeAllocating) {
  TiffWriteOptions options;
  options.compression = TiffCompression::kDeflate;
  auto bytes = encodeTiff(pattern(CV_16UC1), options);
  ASSERT_TRUE(bytes.ok());
  std::string huge = *bytes;
  patchTag(huge, 256, 60000);
  patchTag(huge, 257, 60000);
  auto r = decodeTiff(huge, nullptr, {}, "huge.tiff");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << r.status();
  EXPECT_THAT(messageOf(r.status()), HasSubstr("huge.tiff: image of 60000×60000 pixels"));
}

}  // namespace
}  // namespace mvhsi::io
