// SPDX-License-Identifier: Apache-2.0
#include "core/io/tiff.h"

#include <tiffio.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <system_error>

#include "core/base/atomic_file.h"

namespace mvhsi::io {
namespace {

namespace fs = std::filesystem;

// libtiff's errors for one handle, collected here (warnings are dropped) instead of going to stderr.
struct Messages {
  std::string errors;
};

int collect(TIFF*, void* user, const char* module, const char* fmt_str, va_list ap) {
  auto* m = static_cast<Messages*>(user);
  char buf[512];
  std::vsnprintf(buf, sizeof buf, fmt_str, ap);
  if (!m->errors.empty()) m->errors += "; ";
  m->errors += module ? fmt::format("{}: {}", module, buf) : std::string(buf);
  return 1;  // handled: libtiff calls no other handler
}

int ignore(TIFF*, void*, const char*, const char*, va_list) { return 1; }

// A TIFF in memory for TIFFClientOpenExt: read from `in`, or written into `out`.
struct MemFile {
  std::string_view in{};
  std::string* out = nullptr;
  toff_t pos = 0;
  size_t size() const { return out ? out->size() : in.size(); }
  const char* data() const { return out ? out->data() : in.data(); }
};

tmsize_t memRead(thandle_t h, void* buf, tmsize_t n) {
  auto* f = static_cast<MemFile*>(h);
  if (f->pos >= f->size()) return 0;
  const tmsize_t k = std::min<tmsize_t>(n, tmsize_t(f->size() - f->pos));
  std::memcpy(buf, f->data() + f->pos, size_t(k));
  f->pos += toff_t(k);
  return k;
}
tmsize_t memWrite(thandle_t h, void* buf, tmsize_t n) {
  auto* f = static_cast<MemFile*>(h);
  if (!f->out) return 0;
  if (f->pos + toff_t(n) > f->out->size()) f->out->resize(size_t(f->pos + toff_t(n)));
  std::memcpy(f->out->data() + f->pos, buf, size_t(n));
  f->pos += toff_t(n);
  return n;
}
toff_t memSeek(thandle_t h, toff_t off, int whence) {
  auto* f = static_cast<MemFile*>(h);
  switch (whence) {
    case SEEK_SET:
      f->pos = off;
      break;
    case SEEK_CUR:
      f->pos += off;
      break;
    case SEEK_END:
      f->pos = f->size() + off;
      break;
    default:
      return toff_t(-1);
  }
  return f->pos;
}
int memClose(thandle_t) { return 0; }
toff_t memSize(thandle_t h) { return static_cast<MemFile*>(h)->size(); }
int memMap(thandle_t, void**, toff_t*) { return 0; }
void memUnmap(thandle_t, void*, toff_t) {}

// An open TIFF and the messages libtiff reported for it; closed (and flushed) on destruction.
class Handle {
 public:
  static Handle file(const fs::path& path, const char* mode) {
    Handle h;
    TIFFOpenOptions* opts = h.options();
    h.tiff_.reset(TIFFOpenExt(path.c_str(), mode, opts));
    TIFFOpenOptionsFree(opts);
    return h;
  }
  static Handle memory(MemFile& mem, const char* mode, std::string_view name) {
    Handle h;
    TIFFOpenOptions* opts = h.options();
    h.tiff_.reset(TIFFClientOpenExt(std::string(name).c_str(), mode, &mem, memRead, memWrite, memSeek,
                                    memClose, memSize, memMap, memUnmap, opts));
    TIFFOpenOptionsFree(opts);
    return h;
  }
  TIFF* get() const { return tiff_.get(); }
  explicit operator bool() const { return tiff_ != nullptr; }
  // Closes the file (libtiff writes what it buffered); the messages stay readable.
  void close() { tiff_.reset(); }
  const std::string& errors() const { return messages_->errors; }
  std::string errorsOr(std::string_view fallback) const {
    return errors().empty() ? std::string(fallback) : errors();
  }

 private:
  Handle() : messages_(std::make_unique<Messages>()) {}
  TIFFOpenOptions* options() {
    TIFFOpenOptions* opts = TIFFOpenOptionsAlloc();
    TIFFOpenOptionsSetErrorHandlerExtR(opts, collect, messages_.get());
    TIFFOpenOptionsSetWarningHandlerExtR(opts, ignore, nullptr);
    return opts;
  }
  struct Closer {
    void operator()(TIFF* t) const { TIFFClose(t); }
  };
  std::unique_ptr<Messages> messages_;  // declared first: outlives the handle, whose close may report
  std::unique_ptr<TIFF, Closer> tiff_;
};

// RGB(A) ↔ BGR(A) for any depth: cvtColor (vectorised) where it takes the depth, split/merge for 16S/64F.
cv::Mat swapRedBlue(const cv::Mat& in) {
  const int depth = in.depth();
  if ((depth == CV_8U || depth == CV_16U || depth == CV_32F) && (in.channels() == 3 || in.channels() == 4)) {
    cv::Mat out;
    cv::cvtColor(in, out, in.channels() == 3 ? cv::COLOR_BGR2RGB : cv::COLOR_BGRA2RGBA);
    return out;
  }
  std::vector<cv::Mat> ch;
  cv::split(in, ch);
  std::swap(ch[0], ch[2]);
  cv::Mat out;
  cv::merge(ch, out);
  return out;
}

StatusOr<cv::Mat> readViaRgba(TIFF* t, std::string_view where, const Handle& h, uint32_t w, uint32_t hgt) {
  cv::Mat rgba(static_cast<int>(hgt), static_cast<int>(w), CV_8UC4);
  if (!TIFFReadRGBAImageOriented(t, w, hgt, reinterpret_cast<uint32_t*>(rgba.data), ORIENTATION_TOPLEFT, 0))
    return absl::DataLossError(fmt::format("{}: cannot decode image ({})", where, h.errors()));
  // ABGR packed words are R,G,B,A bytes on a little-endian host.
  cv::Mat bgr;
  cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
  return bgr;
}

// Bounds of a page this reader decodes: a side, and the bytes decoding holds at its peak (a DSLR frame takes
// 73 MB, a float64 point map of it 586 MB).
constexpr uint32_t kMaxTiffSide = 65535;
constexpr double kMaxTiffDecodedBytes = 1024.0 * 1024 * 1024;

struct Layout {
  uint32_t width = 0, height = 0;
  uint16_t bits = 1, samples = 1, format = SAMPLEFORMAT_UINT, planar = PLANARCONFIG_CONTIG, photometric = 0;
  int depth = -1;  // OpenCV depth; -1 when not one of ours
};

Layout layoutOf(TIFF* t) {
  Layout l;
  TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &l.width);
  TIFFGetField(t, TIFFTAG_IMAGELENGTH, &l.height);
  TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &l.bits);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &l.samples);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLEFORMAT, &l.format);
  TIFFGetFieldDefaulted(t, TIFFTAG_PLANARCONFIG, &l.planar);
  TIFFGetFieldDefaulted(t, TIFFTAG_PHOTOMETRIC, &l.photometric);
  if (l.format == SAMPLEFORMAT_UINT && l.bits == 8) l.depth = CV_8U;
  if (l.format == SAMPLEFORMAT_UINT && l.bits == 16) l.depth = CV_16U;
  if (l.format == SAMPLEFORMAT_INT && l.bits == 16) l.depth = CV_16S;
  if (l.format == SAMPLEFORMAT_IEEEFP && l.bits == 32) l.depth = CV_32F;
  if (l.format == SAMPLEFORMAT_IEEEFP && l.bits == 64) l.depth = CV_64F;
  return l;
}

// Reads the samples of the current directory (strips or tiles, contiguous or planar) into `img`.
Status readSamples(TIFF* t, std::string_view where, const Handle& h, const Layout& l, cv::Mat& img) {
  const size_t sample_bytes = l.bits / 8;
  const int channels = img.channels();
  const int planes = l.planar == PLANARCONFIG_SEPARATE ? channels : 1;
  const int per_plane_channels = planes == 1 ? channels : 1;
  // Copies a decoded block (bw×bh samples of one plane) into img at (x0, y0).
  auto place = [&](const uint8_t* src, uint32_t x0, uint32_t y0, uint32_t bw, uint32_t bh, int plane) {
    for (uint32_t y = 0; y < bh && y0 + y < l.height; ++y) {
      const uint8_t* s = src + static_cast<size_t>(y) * bw * per_plane_channels * sample_bytes;
      uint8_t* d = img.ptr<uint8_t>(static_cast<int>(y0 + y));
      const uint32_t n = std::min(bw, l.width - x0);
      if (planes == 1) {
        std::memcpy(d + x0 * channels * sample_bytes, s, n * channels * sample_bytes);
      } else {
        for (uint32_t x = 0; x < n; ++x)
          std::memcpy(d + ((x0 + x) * channels + plane) * sample_bytes, s + x * sample_bytes, sample_bytes);
      }
    }
  };
  if (TIFFIsTiled(t)) {
    uint32_t tw = 0, th = 0;
    TIFFGetField(t, TIFFTAG_TILEWIDTH, &tw);
    TIFFGetField(t, TIFFTAG_TILELENGTH, &th);
    std::vector<uint8_t> buf(static_cast<size_t>(TIFFTileSize(t)));
    for (int p = 0; p < planes; ++p)
      for (uint32_t y = 0; y < l.height; y += th)
        for (uint32_t x = 0; x < l.width; x += tw) {
          if (TIFFReadTile(t, buf.data(), x, y, 0, static_cast<uint16_t>(p)) < 0)
            return absl::DataLossError(
                fmt::format("{}: corrupt tile at ({}, {}): {}", where, x, y, h.errors()));
          place(buf.data(), x, y, tw, th, p);
        }
    return OkStatus();
  }
  uint32_t rps = l.height;
  TIFFGetFieldDefaulted(t, TIFFTAG_ROWSPERSTRIP, &rps);
  rps = std::min(rps, l.height);
  std::vector<uint8_t> buf(static_cast<size_t>(TIFFStripSize(t)));
  for (int p = 0; p < planes; ++p)
    for (uint32_t y = 0; y < l.height; y += rps) {
      const tstrip_t strip = TIFFComputeStrip(t, y, static_cast<uint16_t>(p));
      if (TIFFReadEncodedStrip(t, strip, buf.data(), static_cast<tmsize_t>(buf.size())) < 0)
        return absl::DataLossError(fmt::format("{}: corrupt strip at row {}: {}", where, y, h.errors()));
      place(buf.data(), 0, y, l.width, rps, p);
    }
  return OkStatus();
}

TiffTags tagsOf(TIFF* t) {
  TiffTags tags;
  char* s = nullptr;
  if (TIFFGetField(t, TIFFTAG_IMAGEDESCRIPTION, &s) && s) tags.description = s;
  if (TIFFGetField(t, TIFFTAG_SOFTWARE, &s) && s) tags.software = s;
  if (TIFFGetField(t, TIFFTAG_DATETIME, &s) && s) tags.datetime = s;
  uint16_t maxv = 0;
  if (TIFFGetField(t, TIFFTAG_MAXSAMPLEVALUE, &maxv) && maxv > 0) {
    while ((1u << tags.significant_bits) <= maxv) ++tags.significant_bits;
  }
  return tags;
}

// The current directory of `h` as an image.
StatusOr<cv::Mat> decodePage(const Handle& h, std::string_view where, TiffChannels channels) {
  TIFF* t = h.get();
  const Layout l = layoutOf(t);
  if (l.width == 0 || l.height == 0)
    return absl::DataLossError(fmt::format("{}: image has zero size", where));
  // The size fields are 32-bit: a few corrupt bytes must not become a negative cv::Mat size or a multi-GiB
  // allocation before libtiff finds the strips missing (found by fuzzing: tests/fuzz/corpus/tiff/regress-*).
  const bool simple_photometric = l.photometric == PHOTOMETRIC_MINISBLACK || l.photometric == PHOTOMETRIC_RGB;
  const bool via_rgba = l.depth < 0 || !simple_photometric || l.samples < 1 || l.samples > 4;
  // What decoding holds at its peak: RGBA words and their BGR conversion, or the samples and the colour copy.
  const double pixel_bytes = via_rgba ? 7.0 : 2.0 * static_cast<double>(l.samples) * l.bits / 8;
  const double bytes = static_cast<double>(l.width) * l.height * pixel_bytes;
  if (l.width > kMaxTiffSide || l.height > kMaxTiffSide || bytes > kMaxTiffDecodedBytes)
    return absl::InvalidArgumentError(
        fmt::format("{}: image of {}×{} pixels ({} samples of {} bits) is beyond "
                    "what this reader handles",
                    where, l.width, l.height, l.samples, l.bits));
  if (via_rgba) {
    if (l.bits <= 8) return readViaRgba(t, where, h, l.width, l.height);
    return absl::InvalidArgumentError(
        fmt::format("{}: unsupported TIFF layout ({} bits, sample format {}, {} samples, photometric {})",
                    where, l.bits, l.format, l.samples, l.photometric));
  }
  cv::Mat img(static_cast<int>(l.height), static_cast<int>(l.width), CV_MAKETYPE(l.depth, l.samples));
  MVHSI_RETURN_IF_ERROR(readSamples(t, where, h, l, img));
  if (l.samples >= 3 && channels == TiffChannels::kColour) return swapRedBlue(img);
  return img;
}

Status openError(const fs::path& path, const Handle& h) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return absl::NotFoundError(fmt::format("{}: no such file", path.string()));
  return absl::DataLossError(
      fmt::format("{}: not a readable TIFF file ({})", path.string(), h.errorsOr("unknown")));
}

StatusOr<cv::Mat> readPage(const Handle& h, std::string_view where, const TiffReadOptions& options,
                           TiffTags* tags) {
  if (options.page < 0 || (options.page > 0 && !TIFFSetDirectory(h.get(), static_cast<tdir_t>(options.page))))
    return absl::OutOfRangeError(fmt::format("{}: has no page {}", where, options.page));
  MVHSI_ASSIGN_OR_RETURN(cv::Mat img, decodePage(h, where, options.channels));
  if (tags) *tags = tagsOf(h.get());
  return img;
}

Status checkWritable(const cv::Mat& image, size_t page, size_t pages) {
  const int depth = image.depth(), channels = image.channels();
  const std::string which = pages > 1 ? fmt::format("page {}: ", page) : "";
  if (image.empty()) return absl::InvalidArgumentError(which + "refusing to write an empty image");
  if ((depth != CV_8U && depth != CV_16U && depth != CV_32F && depth != CV_64F) || channels > 4)
    return absl::InvalidArgumentError(
        fmt::format("{}cannot write image type {} as TIFF (need 8U/16U/32F/64F with 1 to 4 channels)", which,
                    image.type()));
  return OkStatus();
}

uint16_t codecOf(TiffCompression c) {
  switch (c) {
    case TiffCompression::kLzw:
      return COMPRESSION_LZW;
    case TiffCompression::kDeflate:
      return COMPRESSION_ADOBE_DEFLATE;
    case TiffCompression::kZstd:
      return COMPRESSION_ZSTD;
    case TiffCompression::kNone:
      break;
  }
  return COMPRESSION_NONE;
}

// Tags of one page written as `options` says.
void setPageFields(TIFF* tf, const cv::Mat& image, const std::string& description, const TiffWriteOptions& o,
                   size_t page, size_t pages) {
  const int depth = image.depth(), channels = image.channels();
  const bool is_float = depth == CV_32F || depth == CV_64F;
  TIFFSetField(tf, TIFFTAG_IMAGEWIDTH, static_cast<uint32_t>(image.cols));
  TIFFSetField(tf, TIFFTAG_IMAGELENGTH, static_cast<uint32_t>(image.rows));
  TIFFSetField(tf, TIFFTAG_BITSPERSAMPLE, static_cast<uint16_t>(CV_ELEM_SIZE1(depth) * 8));
  TIFFSetField(tf, TIFFTAG_SAMPLESPERPIXEL, static_cast<uint16_t>(channels));
  TIFFSetField(tf, TIFFTAG_SAMPLEFORMAT,
               static_cast<uint16_t>(is_float ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT));
  TIFFSetField(tf, TIFFTAG_PHOTOMETRIC,
               static_cast<uint16_t>(channels >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK));
  if (channels == 2 || channels == 4) {
    const uint16_t extra =
        o.channels == TiffChannels::kColour ? EXTRASAMPLE_UNASSALPHA : EXTRASAMPLE_UNSPECIFIED;
    TIFFSetField(tf, TIFFTAG_EXTRASAMPLES, static_cast<uint16_t>(1), &extra);
  }
  TIFFSetField(tf, TIFFTAG_PLANARCONFIG, static_cast<uint16_t>(PLANARCONFIG_CONTIG));
  if (o.orientation_tag) TIFFSetField(tf, TIFFTAG_ORIENTATION, static_cast<uint16_t>(ORIENTATION_TOPLEFT));
  const uint16_t compression = codecOf(o.compression);
  TIFFSetField(tf, TIFFTAG_COMPRESSION, compression);
  if (compression != COMPRESSION_NONE) {
    uint16_t predictor = PREDICTOR_HORIZONTAL;
    if (is_float)
      predictor = o.predictor == TiffPredictor::kFloatingPoint ? PREDICTOR_FLOATINGPOINT : PREDICTOR_NONE;
    if (o.predictor == TiffPredictor::kNone) predictor = PREDICTOR_NONE;
    TIFFSetField(tf, TIFFTAG_PREDICTOR, predictor);
  }
  const int level = o.level > 0 ? o.level : 1;
  if (compression == COMPRESSION_ADOBE_DEFLATE) TIFFSetField(tf, TIFFTAG_ZIPQUALITY, level);
  if (compression == COMPRESSION_ZSTD) TIFFSetField(tf, TIFFTAG_ZSTD_LEVEL, level);
  if (pages > 1) {
    TIFFSetField(tf, TIFFTAG_SUBFILETYPE, static_cast<uint32_t>(FILETYPE_PAGE));
    TIFFSetField(tf, TIFFTAG_PAGENUMBER, static_cast<uint16_t>(page), static_cast<uint16_t>(pages));
  }
  if (!description.empty()) TIFFSetField(tf, TIFFTAG_IMAGEDESCRIPTION, description.c_str());
  if (!o.software.empty()) TIFFSetField(tf, TIFFTAG_SOFTWARE, o.software.c_str());
  if (!o.datetime.empty()) TIFFSetField(tf, TIFFTAG_DATETIME, o.datetime.c_str());
  const int bits = CV_ELEM_SIZE1(depth) * 8;
  if (o.significant_bits > 0 && o.significant_bits < bits && !is_float)
    TIFFSetField(tf, TIFFTAG_MAXSAMPLEVALUE, static_cast<uint16_t>((1u << o.significant_bits) - 1));
  TIFFSetField(tf, TIFFTAG_ROWSPERSTRIP,
               o.rows_per_strip > 0 ? static_cast<uint32_t>(o.rows_per_strip) : TIFFDefaultStripSize(tf, 0));
}

Status writePage(const Handle& h, const cv::Mat& image, const std::string& description,
                 const TiffWriteOptions& options, size_t page, size_t pages) {
  TIFF* tf = h.get();
  const cv::Mat file_order =
      image.channels() >= 3 && options.channels == TiffChannels::kColour ? swapRedBlue(image) : image;
  setPageFields(tf, file_order, description, options, page, pages);
  // libtiff's predictors difference the row in place, so a compressed page gets a scratch copy of each row,
  // which is also where float samples are rounded; an uncompressed exact one is read as it is (libtiff copies
  // it into its strip buffer).
  const int bits = options.float_mantissa_bits;
  const bool round = file_order.depth() == CV_32F && bits > 0 && bits < 23;
  const bool in_place = options.compression != TiffCompression::kNone || round;
  std::vector<uint8_t> row(in_place ? file_order.cols * file_order.elemSize() : 0);
  for (int y = 0; y < file_order.rows; ++y) {
    void* data = const_cast<uint8_t*>(file_order.ptr<uint8_t>(y));
    if (in_place) data = std::memcpy(row.data(), data, row.size());
    if (round) roundFloatMantissa(static_cast<float*>(data), row.size() / sizeof(float), bits);
    if (TIFFWriteScanline(tf, data, static_cast<uint32_t>(y), 0) < 0)
      return absl::ResourceExhaustedError(fmt::format(
          "writing {}row {} failed: {}", pages > 1 ? fmt::format("page {} ", page) : "", y, h.errors()));
  }
  if (!TIFFWriteDirectory(tf))
    return absl::ResourceExhaustedError(fmt::format("writing failed: {}", h.errors()));
  return OkStatus();
}

}  // namespace

void roundFloatMantissa(float* values, size_t count, int bits) {
  if (bits <= 0 || bits >= 23) return;
  constexpr uint32_t kExponent = 0x7f800000u;
  const uint32_t drop = static_cast<uint32_t>(23 - bits);
  const uint32_t half = 1u << (drop - 1), keep = ~((1u << drop) - 1u);
  for (size_t i = 0; i < count; ++i) {
    uint32_t u;
    std::memcpy(&u, &values[i], sizeof u);
    if ((u & kExponent) == kExponent) continue;  // NaN, ±Inf
    uint32_t r = (u + half) & keep;              // a carry into the exponent is the correct rounding
    if ((r & kExponent) == kExponent) r = u & keep;
    std::memcpy(&values[i], &r, sizeof r);
  }
}

TiffWriteOptions frameTiffOptions(const cv::Mat& image, const TiffTags& tags) {
  TiffWriteOptions o{.compression = TiffCompression::kDeflate,
                     .description = tags.description,
                     .software = tags.software,
                     .datetime = tags.datetime,
                     .significant_bits = tags.significant_bits};
  if (image.channels() == 1)
    o.rows_per_strip = int(std::max<size_t>(1, (64 * 1024) / (size_t(image.cols) * image.elemSize())));
  return o;
}

StatusOr<int> tiffPageCount(const fs::path& path) {
  const Handle h = Handle::file(path, "r");
  if (!h) return openError(path, h);
  return static_cast<int>(TIFFNumberOfDirectories(h.get()));
}

StatusOr<cv::Mat> readTiff(const fs::path& path, int page) {
  return readTiff(path, TiffReadOptions{.page = page});
}

StatusOr<cv::Mat> readTiff(const fs::path& path, const TiffReadOptions& options, TiffTags* tags) {
  const Handle h = Handle::file(path, "r");
  if (!h) return openError(path, h);
  return readPage(h, path.string(), options, tags);
}

StatusOr<std::vector<TiffPage>> readTiffPages(const fs::path& path, TiffChannels channels) {
  const Handle h = Handle::file(path, "r");
  if (!h) return openError(path, h);
  std::vector<TiffPage> pages;
  do {
    const std::string where =
        pages.empty() ? path.string() : fmt::format("{}: page {}", path.string(), pages.size());
    MVHSI_ASSIGN_OR_RETURN(cv::Mat img, decodePage(h, where, channels));
    pages.push_back({std::move(img), tagsOf(h.get()).description});
  } while (TIFFReadDirectory(h.get()));
  return pages;
}

StatusOr<cv::Mat> decodeTiff(std::string_view bytes, TiffTags* tags, const TiffReadOptions& options,
                             std::string_view source) {
  MemFile mem{.in = bytes};
  const Handle h = Handle::memory(mem, "r", source);
  if (!h)
    return absl::DataLossError(
        fmt::format("{}: not a readable TIFF file ({})", source, h.errorsOr("unknown")));
  return readPage(h, source, options, tags);
}

StatusOr<std::string> encodeTiff(const std::vector<TiffPage>& pages, const TiffWriteOptions& options) {
  if (pages.empty()) return absl::InvalidArgumentError("no pages to write");
  for (size_t i = 0; i < pages.size(); ++i)
    MVHSI_RETURN_IF_ERROR(checkWritable(pages[i].image, i, pages.size()));
  std::string bytes;
  size_t pixel_bytes = 0;
  for (const TiffPage& page : pages) pixel_bytes += page.image.total() * page.image.elemSize() + 64 * 1024;
  bytes.reserve(pixel_bytes);  // one allocation for an uncompressed file, not a doubling series of copies
  MemFile mem{.out = &bytes};
  Handle h = Handle::memory(mem, "w", "memory");
  if (!h) return absl::InternalError(fmt::format("cannot open a TIFF in memory: {}", h.errorsOr("unknown")));
  for (size_t i = 0; i < pages.size(); ++i) {
    const std::string& description =
        pages[i].description.empty() ? options.description : pages[i].description;
    MVHSI_RETURN_IF_ERROR(writePage(h, pages[i].image, description, options, i, pages.size()));
  }
  h.close();
  if (!h.errors().empty()) return absl::InternalError(h.errors());
  return bytes;
}

StatusOr<std::string> encodeTiff(const cv::Mat& image, const TiffWriteOptions& options) {
  return encodeTiff(std::vector<TiffPage>{{image, ""}}, options);
}

Status writeTiffPages(const fs::path& path, const std::vector<TiffPage>& pages,
                      const TiffWriteOptions& options) {
  auto bytes = encodeTiff(pages, options);
  if (!bytes.ok()) return annotate(bytes.status(), path.string());
  return writeFileAtomic(path, *bytes);
}

Status writeTiff(const fs::path& path, const cv::Mat& image, const TiffWriteOptions& options) {
  return writeTiffPages(path, {{image, ""}}, options);
}

}  // namespace mvhsi::io
