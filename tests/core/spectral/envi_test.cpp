// SPDX-License-Identifier: Apache-2.0
#include "core/spectral/envi.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>

#include "core/base/atomic_file.h"
#include "tests/core/spectral/temp_dir.h"

namespace mvhsi::spectral {
namespace {

using mvhsi::testing::TempDir;
using ::testing::HasSubstr;

// Value of band b at (x, y) in the synthetic foreign files: distinct for every sample, so a wrong
// interleave or byte order cannot pass.
double truthValue(int b, int y, int x) { return 100.0 * b + 10.0 * y + x + 0.25; }

template <typename T>
void appendSample(std::string& out, double v, bool big_endian) {
  T t = static_cast<T>(v);
  char bytes[sizeof(T)];
  std::memcpy(bytes, &t, sizeof(T));
  if (big_endian) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

// Writes a foreign-style ENVI file pair by hand (not with writeEnvi) so the reader is tested against the
// format.
template <typename T>
void writeForeign(const std::filesystem::path& base, int data_type, const std::string& interleave, bool big,
                  int W, int H, int B, int offset = 0) {
  std::string data(static_cast<size_t>(offset), '\x7f');
  auto put = [&](int b, int y, int x) { appendSample<T>(data, truthValue(b, y, x), big); };
  if (interleave == "bsq") {
    for (int b = 0; b < B; ++b)
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) put(b, y, x);
  } else if (interleave == "bil") {
    for (int y = 0; y < H; ++y)
      for (int b = 0; b < B; ++b)
        for (int x = 0; x < W; ++x) put(b, y, x);
  } else {
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int b = 0; b < B; ++b) put(b, y, x);
  }
  std::ofstream(base.string() + ".img", std::ios::binary) << data;
  std::string wl;
  for (int b = 0; b < B; ++b) wl += (b ? ",\n   " : "") + std::to_string(0.5 + 0.02 * b);
  std::ofstream(base.string() + ".hdr")
      << "ENVI\n; written by another tool\nDescription = {\n  foreign cube, with = signs and, commas }\n"
      << "Samples = " << W << "\nLINES   =  " << H << "\nbands= " << B << "\nheader offset = " << offset
      << "\nfile type = ENVI Standard\ndata type = " << data_type << "\nInterleave = " << interleave
      << "\nbyte order = " << (big ? 1 : 0) << "\nwavelength units = Micrometers\nwavelength = {\n   " << wl
      << "\n}\nfwhm = {" << std::string(static_cast<size_t>(B - 1), ' ') <<
      [&] {
        std::string f;
        for (int b = 0; b < B; ++b) f += (b ? ", " : "") + std::string("0.007");
        return f;
      }()
      << "}\n";
}

struct Case {
  int data_type;
  std::string interleave;
  bool big;
};

class EnviForeign : public ::testing::TestWithParam<Case> {};

TEST_P(EnviForeign, ReadsEveryInterleaveTypeAndByteOrder) {
  const Case c = GetParam();
  TempDir dir;
  const auto base = dir / "foreign";
  const int W = 7, H = 5, B = 4;
  switch (c.data_type) {
    case 2:
      writeForeign<int16_t>(base, 2, c.interleave, c.big, W, H, B, 16);
      break;
    case 4:
      writeForeign<float>(base, 4, c.interleave, c.big, W, H, B);
      break;
    case 5:
      writeForeign<double>(base, 5, c.interleave, c.big, W, H, B);
      break;
    case 12:
      writeForeign<uint16_t>(base, 12, c.interleave, c.big, W, H, B, 3);
      break;
  }
  std::vector<std::string> notes;
  auto cube = readEnvi(base.string() + ".hdr", &notes);
  ASSERT_TRUE(cube.ok()) << cube.status();
  ASSERT_EQ(cube->bandCount(), B);
  ASSERT_EQ(cube->width(), W);
  ASSERT_EQ(cube->height(), H);
  EXPECT_EQ(cube->depth(), c.data_type == 12 ? CV_16U : CV_32F);
  // Micrometres converted to nm; FWHM in the same units.
  EXPECT_NEAR(cube->band(1).wavelength_nm, 520.0, 1e-9);
  EXPECT_NEAR(cube->band(3).fwhm_nm, 7.0, 1e-9);
  const bool integer = c.data_type == 2 || c.data_type == 12;
  for (int b = 0; b < B; ++b) {
    for (int y = 0; y < H; ++y) {
      for (int x = 0; x < W; ++x) {
        const double expect = integer ? std::trunc(truthValue(b, y, x)) : truthValue(b, y, x);
        const double got =
            cube->depth() == CV_16U ? cube->plane(b).at<uint16_t>(y, x) : cube->plane(b).at<float>(y, x);
        ASSERT_EQ(got, expect) << "band " << b << " (" << x << "," << y << ")";
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllLayouts, EnviForeign,
                         ::testing::Values(Case{12, "bsq", false}, Case{12, "bil", true},
                                           Case{12, "bip", false}, Case{2, "bsq", true},
                                           Case{2, "bil", false}, Case{2, "bip", true}, Case{4, "bsq", false},
                                           Case{4, "bil", true}, Case{4, "bip", false}, Case{5, "bsq", true},
                                           Case{5, "bil", false}, Case{5, "bip", true}),
                         [](const auto& info) {
                           return "type" + std::to_string(info.param.data_type) + "_" +
                                  info.param.interleave + (info.param.big ? "_big" : "_little");
                         });

TEST(Envi, RoundTripKeepsDataAndMetadata) {
  TempDir dir;
  std::vector<cv::Mat> planes;
  std::vector<Band> bands;
  for (int b = 0; b < 5; ++b) {
    cv::Mat m(6, 9, CV_16U);
    cv::randu(m, 0, 4096);
    planes.push_back(m);
    bands.push_back({520.0 + 20 * b, 7.0, 0.05 * (b + 1), 1.5});
  }
  CubeProvenance prov{"20261214T171120Z-3f9a0c", "", "lctf", 12};
  auto cube = SpectralCube::create(planes, bands, prov).value();
  ASSERT_TRUE(writeEnvi(dir / "cube", cube, "test cube").ok());
  EXPECT_TRUE(std::filesystem::exists(dir / "cube.raw"));
  auto back = readEnvi(dir / "cube.hdr");
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->depth(), CV_16U);
  for (int b = 0; b < 5; ++b) {
    EXPECT_EQ(cv::norm(back->plane(b), planes[b], cv::NORM_INF), 0.0);
    EXPECT_DOUBLE_EQ(back->band(b).wavelength_nm, bands[b].wavelength_nm);
    EXPECT_DOUBLE_EQ(back->band(b).fwhm_nm, 7.0);
    EXPECT_DOUBLE_EQ(back->band(b).exposure_s, bands[b].exposure_s);
    EXPECT_DOUBLE_EQ(back->band(b).gain, 1.5);
  }
  EXPECT_EQ(back->provenance().capture_id, prov.capture_id);
  EXPECT_EQ(back->provenance().mode, "lctf");
  EXPECT_EQ(back->provenance().bit_depth, 12);

  // Float reflectance cube, opened through its data-file name.
  std::vector<cv::Mat> fplanes;
  for (int b = 0; b < 5; ++b) fplanes.emplace_back(3, 4, CV_32F, cv::Scalar(0.1 * b + 0.05));
  auto fcube = SpectralCube::create(fplanes, bands, {}, CubeQuantity::Reflectance).value();
  ASSERT_TRUE(writeEnvi(dir / "refl.hdr", fcube).ok());
  auto fback = readEnvi(dir / "refl.raw");
  ASSERT_TRUE(fback.ok()) << fback.status();
  EXPECT_EQ(fback->quantity(), CubeQuantity::Reflectance);
  EXPECT_FLOAT_EQ(fback->plane(4).at<float>(2, 3), 0.45f);
}

TEST(Envi, ScaleFactorIgnoreValueAndMissingUnits) {
  const std::string hdr =
      "ENVI\nsamples = 2\nlines = 1\nbands = 5\ndata type = 2\ninterleave = bsq\nbyte order = 0\n"
      "reflectance scale factor = 10000\ndata ignore value = -9999\nwavelength = "
      "{0.52,0.54,0.56,0.576,0.6}\n";
  auto h = parseEnviHeader(hdr, "x.hdr");
  ASSERT_TRUE(h.ok()) << h.status();
  EXPECT_NEAR(h->wavelength_nm[3], 576.0, 1e-9);  // no units, values < 30: micrometres
  EXPECT_FALSE(h->notes.empty());
  TempDir dir;
  std::string data;
  for (int i = 0; i < 10; ++i) appendSample<int16_t>(data, i == 3 ? -9999 : 1000 * i, false);
  ASSERT_TRUE(writeFileAtomic(dir / "s.dat", data).ok());
  ASSERT_TRUE(writeFileAtomic(dir / "s.hdr", hdr).ok());
  auto cube = readEnvi(dir / "s.hdr");
  ASSERT_TRUE(cube.ok()) << cube.status();
  EXPECT_EQ(cube->quantity(), CubeQuantity::Reflectance);
  EXPECT_FLOAT_EQ(cube->plane(2).at<float>(0, 0), 0.4f);
  EXPECT_TRUE(std::isnan(cube->plane(1).at<float>(0, 1)));
}

struct Malformed {
  const char* name;
  std::string header;
  std::string message;
};

class EnviMalformed : public ::testing::TestWithParam<Malformed> {};

TEST_P(EnviMalformed, NamesTheKeyAndLine) {
  auto h = parseEnviHeader(GetParam().header, "bad.hdr");
  ASSERT_FALSE(h.ok());
  EXPECT_EQ(h.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(h.status()), HasSubstr(GetParam().message)) << h.status();
}

const std::string kGood =
    "samples = 4\nlines = 3\nbands = 5\ndata type = 12\ninterleave = bsq\nbyte order = 0\n";

INSTANTIATE_TEST_SUITE_P(
    Headers, EnviMalformed,
    ::testing::Values(
        Malformed{"no_magic", "samples = 4\n", "bad.hdr: line 1: not an ENVI header"},
        Malformed{"empty", "", "empty file"},
        Malformed{"missing_samples", "ENVI\nlines = 3\nbands = 5\ndata type = 12\n", "'samples' is missing"},
        Malformed{"bad_lines", "ENVI\nsamples = 4\nlines = three\nbands = 5\ndata type = 12\n",
                  "line 3: key 'lines': expected an integer ≥ 1, got 'three'"},
        Malformed{"zero_bands", "ENVI\nsamples = 4\nlines = 3\nbands = 0\ndata type = 12\n", "key 'bands'"},
        Malformed{"bad_type", "ENVI\n" + kGood + "data type = 6\n", "data type 6 is not supported"},
        Malformed{"bad_interleave", "ENVI\n" + kGood + "interleave = bip2\n",
                  "key 'interleave': expected bsq"},
        Malformed{"bad_byte_order", "ENVI\n" + kGood + "byte order = 2\n", "key 'byte order'"},
        Malformed{"not_key_value", "ENVI\n" + kGood + "this line has no equals\n",
                  "line 8: expected 'key = value'"},
        Malformed{"unclosed_brace", "ENVI\n" + kGood + "wavelength = {520, 540,\n560, 576, 600\n",
                  "line 8: key 'wavelength': '{' is never closed"},
        Malformed{"short_wavelength", "ENVI\n" + kGood + "wavelength = {520, 540,\n 560, 576}\n",
                  "key 'wavelength': has 4 values but bands = 5"},
        Malformed{"bad_number", "ENVI\n" + kGood + "wavelength = {520, 540, x560, 576, 600}\n",
                  "value 3 is 'x560'"},
        Malformed{"fwhm_count", "ENVI\n" + kGood + "wavelength = {520,540,560,576,600}\nfwhm = {7,7}\n",
                  "key 'fwhm': has 2 values but bands = 5"},
        Malformed{"trailing_text", "ENVI\n" + kGood + "wavelength = {520,540,560,576,600} extra\n",
                  "after the closing '}'"},
        // Found by fuzzing (tests/fuzz/corpus/envi_header/regress-*): the product overflowed, and a value
        // beyond int was clamped and reported as 2147483647.
        Malformed{"product_overflow",
                  "ENVI\nsamples = 2147483647\nlines = 2147483647\nbands = 2147483647\ndata type = 4\n",
                  "2147483647×2147483647×2147483647 samples is beyond what this reader handles"},
        Malformed{"samples_beyond_int", "ENVI\nsamples = 9000000000\nlines = 1\nbands = 1\ndata type = 4\n",
                  "line 2: key 'samples': 9000000000 is beyond what this reader handles"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(Envi, MissingOrTruncatedDataFiles) {
  TempDir dir;
  ASSERT_TRUE(writeFileAtomic(dir / "a.hdr", "ENVI\n" + kGood).ok());
  auto missing = readEnvi(dir / "a.hdr");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(missing.status()), HasSubstr("tried a, a.raw, a.img"));

  ASSERT_TRUE(writeFileAtomic(dir / "a.raw", std::string(4 * 3 * 5 * 2 - 1, '\0')).ok());
  auto truncated = readEnvi(dir / "a.hdr");
  ASSERT_FALSE(truncated.ok());
  EXPECT_EQ(truncated.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(messageOf(truncated.status()), HasSubstr("has 119 bytes"));
  EXPECT_THAT(messageOf(truncated.status()), HasSubstr("promises 120"));

  auto no_header = readEnvi(dir / "nothing.hdr");
  EXPECT_EQ(no_header.status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace mvhsi::spectral
