// SPDX-License-Identifier: Apache-2.0
#include "core/spectral/envi.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <system_error>

#include "core/base/atomic_file.h"
#include "core/spectral/envi_text.h"

namespace mvhsi::spectral {
namespace {

using namespace envi;

template <typename T>
T loadSample(const char* p, bool swap) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  if (swap) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    std::reverse(b, b + sizeof(T));
    std::memcpy(&v, b, sizeof(T));
  }
  return v;
}

template <typename T, typename Out>
void deinterleave(const char* data, const EnviHeader& h, bool swap, std::vector<cv::Mat>& planes,
                  bool to_float, double scale, std::optional<double> ignore) {
  const size_t W = static_cast<size_t>(h.samples), H = static_cast<size_t>(h.lines),
               B = static_cast<size_t>(h.bands);
  const double inv_scale = 1.0 / scale;
  for (size_t b = 0; b < B; ++b) {
    cv::Mat& plane = planes[b];
    for (size_t y = 0; y < H; ++y) {
      Out* dst = plane.ptr<Out>(static_cast<int>(y));
      for (size_t x = 0; x < W; ++x) {
        size_t idx = 0;
        switch (h.interleave) {
          case EnviInterleave::Bsq:
            idx = (b * H + y) * W + x;
            break;
          case EnviInterleave::Bil:
            idx = (y * B + b) * W + x;
            break;
          case EnviInterleave::Bip:
            idx = (y * W + x) * B + b;
            break;
        }
        const T v = loadSample<T>(data + idx * sizeof(T), swap);
        if (to_float) {
          const double d = static_cast<double>(v);
          dst[x] = (ignore && d == *ignore) ? std::numeric_limits<float>::quiet_NaN()
                                            : static_cast<Out>(d * inv_scale);
        } else {
          dst[x] = static_cast<Out>(v);
        }
      }
    }
  }
}

}  // namespace

StatusOr<std::filesystem::path> findEnviDataFile(const std::filesystem::path& header_path) {
  namespace fs = std::filesystem;
  std::vector<fs::path> tried;
  fs::path base = header_path;
  std::string ext = lower(base.extension().string());
  if (ext == ".hdr") base.replace_extension();
  std::error_code ec;
  auto consider = [&](const fs::path& p) {
    tried.push_back(p);
    return fs::is_regular_file(p, ec);
  };
  if (consider(base)) return base;
  for (const char* e : {".raw", ".img", ".dat", ".bsq", ".bil", ".bip", ".cube", ".RAW", ".IMG", ".DAT"}) {
    fs::path p = base;
    p += e;
    if (consider(p)) return p;
  }
  std::string list;
  for (const auto& p : tried) list += (list.empty() ? "" : ", ") + p.filename().string();
  return absl::NotFoundError(
      fmt::format("{}: no data file next to the header (tried {})", header_path.string(), list));
}

StatusOr<SpectralCube> readEnvi(const std::filesystem::path& path, std::vector<std::string>* notes) {
  namespace fs = std::filesystem;
  fs::path hdr = path;
  if (lower(hdr.extension().string()) != ".hdr") {
    fs::path a = path;
    a += ".hdr";
    fs::path b = path;
    b.replace_extension(".hdr");
    std::error_code ec;
    hdr = fs::exists(a, ec) ? a : b;
  }
  auto text = readFile(hdr);
  if (!text.ok()) return text.status();
  MVHSI_ASSIGN_OR_RETURN(EnviHeader h, parseEnviHeader(*text, hdr.string()));
  MVHSI_ASSIGN_OR_RETURN(fs::path data_path, findEnviDataFile(hdr));
  auto data = readFile(data_path);
  if (!data.ok()) return data.status();
  const size_t bps = bytesPerSample(h.data_type);
  const size_t need = static_cast<size_t>(h.header_offset) + static_cast<size_t>(h.samples) *
                                                                 static_cast<size_t>(h.lines) *
                                                                 static_cast<size_t>(h.bands) * bps;
  if (data->size() < need) {
    return absl::DataLossError(
        fmt::format("{}: has {} bytes, the header {} promises {} ({}×{}×{} samples of {} bytes + {} header "
                    "bytes): truncated "
                    "file or wrong samples/lines/bands/data type",
                    data_path.string(), data->size(), hdr.filename().string(), need, h.samples, h.lines,
                    h.bands, bps, h.header_offset));
  }
  const bool file_big = h.byte_order == 1;
  const bool swap = bps > 1 && (file_big != (std::endian::native == std::endian::big));
  const bool keep_u16 = h.data_type == 12 && !h.reflectance_scale_factor && !h.data_ignore_value;
  const double scale = h.reflectance_scale_factor.value_or(1.0);
  std::vector<cv::Mat> planes;
  for (int b = 0; b < h.bands; ++b) planes.emplace_back(h.lines, h.samples, keep_u16 ? CV_16UC1 : CV_32FC1);
  const char* p = data->data() + h.header_offset;
  switch (h.data_type) {
    case 1:
      deinterleave<uint8_t, float>(p, h, swap, planes, true, scale, h.data_ignore_value);
      break;
    case 2:
      deinterleave<int16_t, float>(p, h, swap, planes, true, scale, h.data_ignore_value);
      break;
    case 3:
      deinterleave<int32_t, float>(p, h, swap, planes, true, scale, h.data_ignore_value);
      break;
    case 4:
      deinterleave<float, float>(p, h, swap, planes, true, scale, h.data_ignore_value);
      break;
    case 5:
      deinterleave<double, float>(p, h, swap, planes, true, scale, h.data_ignore_value);
      break;
    case 12:
      if (keep_u16)
        deinterleave<uint16_t, uint16_t>(p, h, swap, planes, false, 1.0, std::nullopt);
      else
        deinterleave<uint16_t, float>(p, h, swap, planes, true, scale, h.data_ignore_value);
      break;
    default:
      return absl::InternalError("envi: unreachable data type");
  }

  std::vector<Band> bands(static_cast<size_t>(h.bands));
  for (size_t b = 0; b < bands.size(); ++b) {
    if (!h.wavelength_nm.empty()) bands[b].wavelength_nm = h.wavelength_nm[b];
    if (!h.fwhm_nm.empty()) bands[b].fwhm_nm = h.fwhm_nm[b];
  }
  CubeProvenance prov;
  prov.source = hdr.string();
  CubeQuantity quantity = h.reflectance_scale_factor ? CubeQuantity::Reflectance : CubeQuantity::Counts;
  // Keys this project writes (writeEnvi); foreign files simply lack them.
  Entry dummy;
  auto field = [&](const char* k) -> const std::string* {
    auto it = h.fields.find(k);
    return it == h.fields.end() ? nullptr : &it->second;
  };
  if (const auto* s = field("mvhsi capture id")) prov.capture_id = std::string(trim(*s));
  if (const auto* s = field("mvhsi mode")) prov.mode = std::string(trim(*s));
  if (const auto* s = field("mvhsi bit depth")) {
    long long bits = 0;
    if (parseInt(*s, &bits) && bits > 0 && bits <= 16) prov.bit_depth = static_cast<int>(bits);
  }
  if (const auto* s = field("mvhsi quantity")) {
    if (trim(*s) == "reflectance") quantity = CubeQuantity::Reflectance;
  }
  for (const char* key : {"mvhsi exposure s", "mvhsi gain"}) {
    if (const auto* s = field(key)) {
      dummy.value = *s;
      auto list = parseList(hdr.string(), key, dummy);
      if (list.ok() && static_cast<int>(list->size()) == h.bands) {
        for (size_t b = 0; b < bands.size(); ++b) {
          if (std::string_view(key) == "mvhsi gain") {
            if ((*list)[b] > 0.0) bands[b].gain = (*list)[b];
          } else if ((*list)[b] >= 0.0) {
            bands[b].exposure_s = (*list)[b];
          }
        }
      }
    }
  }
  if (notes) {
    for (const auto& n : h.notes) notes->push_back(fmt::format("{}: {}", hdr.filename().string(), n));
  }
  return SpectralCube::create(std::move(planes), std::move(bands), std::move(prov), quantity);
}

namespace {

std::string joinList(const std::vector<double>& v, const char* fmt_spec) {
  std::string out = "{";
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) out += ", ";
    out += fmt::format(fmt::runtime(fmt_spec), v[i]);
  }
  return out + "}";
}

}  // namespace

Status writeEnvi(const std::filesystem::path& base_in, const SpectralCube& cube,
                 std::string_view description) {
  namespace fs = std::filesystem;
  if (cube.empty())
    return absl::InvalidArgumentError(fmt::format("{}: cannot write an empty cube", base_in.string()));
  fs::path base = base_in;
  if (lower(base.extension().string()) == ".hdr") base.replace_extension();
  fs::path hdr = base;
  hdr += ".hdr";
  fs::path raw = base;
  raw += ".raw";
  const bool u16 = cube.depth() == CV_16U;
  const size_t bps = u16 ? 2 : 4;
  const size_t plane_bytes = static_cast<size_t>(cube.width()) * static_cast<size_t>(cube.height()) * bps;
  std::string data;
  data.resize(plane_bytes * static_cast<size_t>(cube.bandCount()));
  for (int b = 0; b < cube.bandCount(); ++b) {
    std::memcpy(data.data() + plane_bytes * static_cast<size_t>(b), cube.plane(b).data, plane_bytes);
  }
  if constexpr (std::endian::native == std::endian::big) {
    for (size_t i = 0; i + bps <= data.size(); i += bps)
      std::reverse(data.begin() + static_cast<long>(i), data.begin() + static_cast<long>(i + bps));
  }
  std::vector<double> exposures, gains;
  for (const Band& b : cube.bands()) {
    exposures.push_back(b.exposure_s);
    gains.push_back(b.gain);
  }
  std::string desc(description.empty() ? "mvhsi spectral cube" : description);
  std::replace(desc.begin(), desc.end(), '}', ')');
  std::string text = "ENVI\n";
  text += fmt::format("description = {{{}}}\n", desc);
  text += fmt::format("samples = {}\nlines = {}\nbands = {}\nheader offset = 0\nfile type = ENVI Standard\n",
                      cube.width(), cube.height(), cube.bandCount());
  text += fmt::format("data type = {}\ninterleave = bsq\nbyte order = 0\n", u16 ? 12 : 4);
  text += "wavelength units = Nanometers\n";
  text += "wavelength = " + joinList(cube.wavelengthsNm(), "{:.4f}") + "\n";
  text += "fwhm = " + joinList(cube.fwhmsNm(), "{:.4f}") + "\n";
  text += "mvhsi exposure s = " + joinList(exposures, "{:.9g}") + "\n";
  text += "mvhsi gain = " + joinList(gains, "{:.9g}") + "\n";
  text += fmt::format("mvhsi quantity = {}\n",
                      cube.quantity() == CubeQuantity::Reflectance ? "reflectance" : "counts");
  const auto& prov = cube.provenance();
  if (!prov.capture_id.empty()) text += fmt::format("mvhsi capture id = {}\n", prov.capture_id);
  if (!prov.mode.empty()) text += fmt::format("mvhsi mode = {}\n", prov.mode);
  if (prov.bit_depth > 0) text += fmt::format("mvhsi bit depth = {}\n", prov.bit_depth);
  // Data first, header last: a header that exists always describes a complete data file.
  MVHSI_RETURN_IF_ERROR(writeFileAtomic(raw, data));
  return writeFileAtomic(hdr, text);
}

}  // namespace mvhsi::spectral
