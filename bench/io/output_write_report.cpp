// SPDX-License-Identifier: Apache-2.0
// output_write_report BEFORE_PROCESSED AFTER_PROCESSED [--repeat N]: the time writing each processed output
// costs (encode + atomic write with fsync, best of N) in two processed/ directories of the same capture, e.g.
// one made by an older build and one by this one. TIFFs are rewritten with the compression each file has
// (uncompressed; deflate 6 with predictor 3 in BEFORE, as depth/confidence/spread were; deflate as the
// pipeline writes now in AFTER), PLYs as they are. Prints a Markdown table.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

#include "core/io/ply.h"
#include "core/io/tiff.h"

namespace {

namespace fs = std::filesystem;

struct Cost {
  double mib = 0, ms = 0;
};

template <typename Write>
double bestMs(int repeat, Write&& write) {
  double best = 1e30;
  for (int i = 0; i < repeat; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!write()) return -1;
    best = std::min(best,
                    std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return best;
}

// Each output of `dir`, rewritten into `scratch` as the pipeline that made it wrote it.
// `old_codec`: compressed files get the codec before this change (deflate level 6, float predictor 3).
std::map<std::string, Cost> costs(const fs::path& dir, const fs::path& scratch, int repeat, bool old_codec) {
  std::map<std::string, Cost> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string ext = e.path().extension().string(), rel = fs::relative(e.path(), dir).generic_string();
    const fs::path tmp = scratch / e.path().filename();
    double ms = -1;
    if (ext == ".tif" || ext == ".tiff") {
      auto img = mvhsi::io::readTiff(e.path(),
                                     mvhsi::io::TiffReadOptions{.channels = mvhsi::io::TiffChannels::kData});
      auto pages = mvhsi::io::readTiffPages(e.path());  // for the page count only
      if (!img.ok() || !pages.ok()) continue;
      // A file that is at least 10 % smaller than its samples was compressed (deflate, the pipeline's only
      // codec).
      const bool compressed = double(fs::file_size(e.path())) < 0.9 * double(img->total() * img->elemSize());
      mvhsi::io::TiffWriteOptions o{.channels = mvhsi::io::TiffChannels::kData};
      if (compressed) o.compression = mvhsi::io::TiffCompression::kDeflate;
      if (compressed && old_codec) {
        o.level = 6;
        o.predictor = mvhsi::io::TiffPredictor::kFloatingPoint;
      }
      ms = bestMs(repeat, [&] { return mvhsi::io::writeTiff(tmp, *img, o).ok(); });
    } else if (ext == ".ply") {
      auto ply = mvhsi::io::readPly(e.path());
      if (!ply.ok()) continue;
      ms = bestMs(repeat, [&] { return mvhsi::io::writePly(tmp, *ply).ok(); });
    } else {
      continue;
    }
    out[rel] = {double(fs::file_size(e.path())) / (1 << 20), ms};
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s BEFORE_PROCESSED AFTER_PROCESSED [--repeat N]\n", argv[0]);
    return 2;
  }
  int repeat = 3;
  if (argc >= 5 && std::string(argv[3]) == "--repeat") repeat = std::max(1, std::atoi(argv[4]));
  const fs::path scratch = fs::temp_directory_path() / fmt::format("output_write_report_{}", ::getpid());
  fs::create_directories(scratch);
  const auto before = costs(argv[1], scratch, repeat, true), after = costs(argv[2], scratch, repeat, false);
  fs::remove_all(scratch);
  std::map<std::string, int> names;
  for (const auto& [k, v] : before) names[k] = 0;
  for (const auto& [k, v] : after) names[k] = 0;
  std::printf(
      "| output | before MiB | before write ms | after MiB | after write ms |\n|---|---:|---:|---:|---:|\n");
  Cost tb, ta;
  auto cell = [](const std::map<std::string, Cost>& m, const std::string& k, Cost& total) {
    const auto it = m.find(k);
    if (it == m.end()) return std::string("– | –");
    total.mib += it->second.mib;
    total.ms += it->second.ms;
    return fmt::format("{:.2f} | {:.0f}", it->second.mib, it->second.ms);
  };
  for (const auto& [k, v] : names) {
    const std::string b = cell(before, k, tb), a = cell(after, k, ta);
    std::printf("| %s | %s | %s |\n", k.c_str(), b.c_str(), a.c_str());
  }
  std::printf("| **TIFF + PLY outputs** | **%.2f** | **%.0f** | **%.2f** | **%.0f** |\n", tb.mib, tb.ms,
              ta.mib, ta.ms);
  return 0;
}
