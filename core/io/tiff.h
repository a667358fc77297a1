// SPDX-License-Identifier: Apache-2.0
// The project's one TIFF codec (libtiff): every TIFF the daemon, the core and the simulated rig read or
// write goes through it. 8/16-bit unsigned and 32/64-bit float samples, 1–4 channels, any number of pages,
// to and from files (written atomically) or memory (the daemon checksums the bytes it writes). libtiff's
// messages are collected per handle and returned in the Status; nothing goes to stderr and no process-wide
// handler is installed.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::io {

// Lossless codecs. kDeflate (Adobe deflate, libtiff's libdeflate path) is the one every TIFF reader decodes
// (ImageJ, tifffile without plug-ins, MATLAB, GDAL, OpenCV); kZstd needs a libtiff built with zstd (Debian's
// is) and, in Python, tifffile with imagecodecs.
enum class TiffCompression { kNone, kLzw, kDeflate, kZstd };

// The predictor of a compressed page.
enum class TiffPredictor {
  kDefault,  // horizontal differencing for integer samples, none for floats: every TIFF reader decodes it
  kFloatingPoint,  // horizontal for integers, the floating-point predictor (3) for floats: smooth float maps
                   // shrink further, but tifffile decodes it only with imagecodecs installed
  kNone
};

// How a cv::Mat's channels map to the file's samples.
enum class TiffChannels {
  kColour,  // a colour image: B,G,R(,A) in memory, R,G,B(,A) in the file; a channel beyond the colour is
            // alpha
  kData     // data channels (x,y,z of a point map, u,v, …): stored in memory order; extra ones unspecified
};

// Metadata tags of a page.
struct TiffTags {
  std::string description{};  // ImageDescription (e.g. the frame's JSON metadata)
  std::string software{};     // Software ("mvhsid 0.1.0 (abc1234)")
  std::string datetime{};     // DateTime "YYYY:MM:DD HH:MM:SS" (UTC)
  int significant_bits = 0;   // MaxSampleValue = 2^bits − 1 (12-bit CCD data in 16-bit samples); 0 = none
};

struct TiffWriteOptions {
  TiffCompression compression = TiffCompression::kNone;
  std::string description{};  // ImageDescription of every page ("" = none)
  TiffChannels channels = TiffChannels::kColour;
  std::string software = "mvhsi";  // "" = no Software tag
  std::string datetime{};          // "" = no DateTime tag
  int significant_bits = 0;        // MaxSampleValue when > 0 and below the sample size
  bool orientation_tag = true;     // Orientation = top-left (readers assume it when absent)
  int rows_per_strip = 0;          // 0 = strips of about 8 KiB (libtiff's default)
  // kDeflate 1 (fast) … 12 (small), kZstd 1 … 19. 0 = the project's default: deflate 1, whose files are
  // within 5 % of level 6's at a third of the time on the rig's frames (bench/io/tiff_codec_report); zstd 1.
  int level = 0;
  TiffPredictor predictor = TiffPredictor::kDefault;  // of a compressed page
  // Float pages: keep this many of float32's 23 mantissa bits, rounded to nearest (relative error ≤
  // 2^-(bits+1)), so that the noise below them stops costing bytes; 0 = every bit (lossless). Lossy: only for
  // measured maps whose noise is far above that error (docs/capture-format.md, "Precision of the maps").
  int float_mantissa_bits = 0;
};

// Rounds finite CV_32F values in place to `bits` (1–22) mantissa bits, to nearest, ties away from zero;
// NaN and ±Inf stay, and a value that would round past the largest float keeps its truncated mantissa.
void roundFloatMantissa(float* values, size_t count, int bits);

// How a capture frame is stored (the daemon's capture store): deflate level 1 with the horizontal predictor,
// lossless and readable by every TIFF reader (zstd is ~10 % smaller but ImageJ's own reader and tifffile
// without imagecodecs cannot open it); mono frames in ~64 KiB strips, colour ones in libtiff's default ~8 KiB
// strips, which deflate the DSLR shot 5 % smaller and faster (bench/io/tiff_codec_report); `tags` kept.
TiffWriteOptions frameTiffOptions(const cv::Mat& image, const TiffTags& tags);

struct TiffPage {
  cv::Mat image{};
  std::string description{};  // ImageDescription ("" when absent); overrides TiffWriteOptions::description
};

struct TiffReadOptions {
  int page = 0;
  TiffChannels channels = TiffChannels::kColour;
};

// Reads one page (directory). Results: CV_8U, CV_16U, CV_32F or CV_64F with 1–4 channels (colour as B,G,R(,A)
// with kColour); any other layout libtiff can decode (palette, YCbCr/JPEG, 1-bit, …) comes back as CV_8UC3
// via its RGBA decoder. NotFound if the file is missing, OutOfRange for a page beyond the last, DataLoss
// (with libtiff's message) for a corrupt file, InvalidArgument for an unsupported layout. `tags` (optional)
// receives the page's metadata.
StatusOr<cv::Mat> readTiff(const std::filesystem::path& path, int page = 0);
StatusOr<cv::Mat> readTiff(const std::filesystem::path& path, const TiffReadOptions& options,
                           TiffTags* tags = nullptr);
// Every page, with its description.
StatusOr<std::vector<TiffPage>> readTiffPages(const std::filesystem::path& path,
                                              TiffChannels channels = TiffChannels::kColour);
StatusOr<int> tiffPageCount(const std::filesystem::path& path);
// The same from bytes in memory; errors name `source`.
StatusOr<cv::Mat> decodeTiff(std::string_view bytes, TiffTags* tags = nullptr,
                             const TiffReadOptions& options = {}, std::string_view source = "TIFF");

// Encodes the pages (CV_8U, CV_16U, CV_32F or CV_64F; 1–4 channels) into TIFF bytes; InvalidArgument for
// other types or an empty image.
StatusOr<std::string> encodeTiff(const std::vector<TiffPage>& pages, const TiffWriteOptions& options = {});
StatusOr<std::string> encodeTiff(const cv::Mat& image, const TiffWriteOptions& options = {});
// Encodes and writes atomically (core/base/atomic_file.h).
Status writeTiff(const std::filesystem::path& path, const cv::Mat& image,
                 const TiffWriteOptions& options = {});
Status writeTiffPages(const std::filesystem::path& path, const std::vector<TiffPage>& pages,
                      const TiffWriteOptions& options = {});

}  // namespace mvhsi::io
