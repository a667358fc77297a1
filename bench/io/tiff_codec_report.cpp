// SPDX-License-Identifier: Apache-2.0
// tiff_codec_report CAPTURE_DIR [--repeat N]: every TIFF under a capture directory (raw frames and processed
// maps) re-encoded in memory with each lossless codec, level and predictor core/io offers: bytes, encode and
// decode time (best of N), and a bit-exact round-trip check; float pages also with the mantissa rounding the
// maps are written with (lossy, docs/capture-format.md). The table the frame and map codecs were chosen
// from (docs/capture-format.md, "Compression").
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "core/io/tiff.h"

namespace {

namespace fs = std::filesystem;
using mvhsi::io::TiffCompression;
using mvhsi::io::TiffPredictor;

struct Variant {
  const char* name;
  TiffCompression compression;
  int level;
  TiffPredictor predictor;
  int strip_bytes;        // 0 = libtiff's default (~8 KiB)
  int mantissa_bits = 0;  // float pages: TiffWriteOptions::float_mantissa_bits (lossy); 0 = exact
};

constexpr Variant kVariants[] = {
    {"none", TiffCompression::kNone, 0, TiffPredictor::kFloatingPoint, 0},
    {"lzw+pred", TiffCompression::kLzw, 0, TiffPredictor::kFloatingPoint, 0},
    {"deflate1+pred", TiffCompression::kDeflate, 1, TiffPredictor::kFloatingPoint, 0},
    {"deflate1+pred 64K", TiffCompression::kDeflate, 1, TiffPredictor::kFloatingPoint, 64 << 10},
    {"deflate1, floats no pred 64K", TiffCompression::kDeflate, 1, TiffPredictor::kDefault, 64 << 10},
    {"deflate4+pred", TiffCompression::kDeflate, 4, TiffPredictor::kFloatingPoint, 0},
    {"deflate6+pred", TiffCompression::kDeflate, 6, TiffPredictor::kFloatingPoint, 0},
    {"deflate1, floats no pred", TiffCompression::kDeflate, 1, TiffPredictor::kDefault, 0},
    {"deflate1, floats 16 mantissa bits", TiffCompression::kDeflate, 1, TiffPredictor::kDefault, 0, 16},
    {"deflate1, floats 12 mantissa bits", TiffCompression::kDeflate, 1, TiffPredictor::kDefault, 0, 12},
    {"deflate6, floats 12 mantissa bits", TiffCompression::kDeflate, 6, TiffPredictor::kDefault, 0, 12},
    {"zstd1+pred", TiffCompression::kZstd, 1, TiffPredictor::kFloatingPoint, 0},
    {"zstd1+pred 64K", TiffCompression::kZstd, 1, TiffPredictor::kFloatingPoint, 64 << 10},
    {"zstd3+pred 64K", TiffCompression::kZstd, 3, TiffPredictor::kFloatingPoint, 64 << 10},
    {"zstd9+pred 64K", TiffCompression::kZstd, 9, TiffPredictor::kFloatingPoint, 64 << 10},
};

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

bool sameBits(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  const size_t row = a.cols * a.elemSize();
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), row) != 0) return false;
  return true;
}

void report(const fs::path& file, const fs::path& root, int repeat) {
  auto pages = mvhsi::io::readTiffPages(file);
  if (!pages.ok()) {
    std::printf("| %s | unreadable: %s |\n", file.string().c_str(),
                std::string(pages.status().message()).c_str());
    return;
  }
  const cv::Mat& img = (*pages)[0].image;
  const std::string rel = fs::relative(file, root).generic_string();
  std::printf("\n### %s (%dx%d, %d ch, %zu-byte samples, %zu page(s), %.2f MiB now)\n\n", rel.c_str(),
              img.cols, img.rows, img.channels(), img.elemSize1(), pages->size(),
              double(fs::file_size(file)) / (1 << 20));
  std::printf("| codec | MiB | ratio | encode ms | decode ms | bit-exact |\n|---|---:|---:|---:|---:|---|\n");
  double raw = 0;
  for (const Variant& v : kVariants) {
    mvhsi::io::TiffWriteOptions o{.compression = v.compression,
                                  .level = v.level,
                                  .predictor = v.predictor,
                                  .float_mantissa_bits = v.mantissa_bits};
    const bool lossy = v.mantissa_bits > 0 && img.depth() == CV_32F;
    if (v.strip_bytes > 0) o.rows_per_strip = std::max(1, int(v.strip_bytes / (img.cols * img.elemSize())));
    double enc = 1e30, dec = 1e30;
    std::string bytes;
    for (int i = 0; i < repeat; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      auto b = mvhsi::io::encodeTiff(*pages, o);
      enc = std::min(enc, msSince(t0));
      if (!b.ok()) {
        std::printf("| %s | error: %s |\n", v.name, std::string(b.status().message()).c_str());
        return;
      }
      bytes = std::move(b).value();
    }
    bool exact = true;
    for (int i = 0; i < repeat; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      auto back = mvhsi::io::decodeTiff(bytes);
      dec = std::min(dec, msSince(t0));
      exact = exact && back.ok() && sameBits(*back, img);
    }
    if (raw == 0) raw = double(bytes.size());
    std::printf("| %s | %.2f | %.2f | %.0f | %.0f | %s |\n", v.name, double(bytes.size()) / (1 << 20),
                raw / double(bytes.size()), enc, dec,
                lossy   ? "lossy by design"
                : exact ? "yes"
                        : "NO");
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CAPTURE_DIR [--repeat N]\n", argv[0]);
    return 2;
  }
  const fs::path root = argv[1];
  int repeat = 3;
  if (argc >= 4 && std::string(argv[2]) == "--repeat") repeat = std::max(1, std::atoi(argv[3]));
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    const std::string ext = e.path().extension().string();
    if (e.is_regular_file() && (ext == ".tif" || ext == ".tiff")) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::printf("# TIFF codecs on %s (best of %d, one thread)\n", root.string().c_str(), repeat);
  for (const auto& f : files) report(f, root, repeat);
  return 0;
}
