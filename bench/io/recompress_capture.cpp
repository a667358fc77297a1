// SPDX-License-Identifier: Apache-2.0
// recompress_capture SRC_CAPTURE DST_CAPTURE: copies a capture directory without processed/, re-encoding its
// frames as the daemon's capture store writes them now (io::frameTiffOptions) and updating the manifest's
// sizes and checksums: an old uncompressed capture and its compressed twin, for before/after comparisons of
// bytes and processing (tools/capture_bytes.py). Prints the time each frame took to encode.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/io/tiff.h"

namespace {

namespace fs = std::filesystem;

int fail(const std::string& what) {
  std::fprintf(stderr, "recompress_capture: %s\n", what.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) return fail("usage: recompress_capture SRC_CAPTURE DST_CAPTURE");
  const fs::path src = argv[1], dst = argv[2];
  auto manifest_text = mvhsi::readFile(src / "manifest.json");
  if (!manifest_text.ok()) return fail(std::string(manifest_text.status().message()));
  nlohmann::json manifest = nlohmann::json::parse(*manifest_text);
  for (auto& entry : manifest["files"]) {
    const std::string rel = entry["path"].get<std::string>();
    fs::create_directories((dst / rel).parent_path());
    mvhsi::io::TiffTags tags;
    auto img = mvhsi::io::readTiff(src / rel, {}, &tags);
    if (!img.ok()) return fail(std::string(img.status().message()));
    const mvhsi::io::TiffWriteOptions o = mvhsi::io::frameTiffOptions(*img, tags);
    const auto t0 = std::chrono::steady_clock::now();
    auto bytes = mvhsi::io::encodeTiff(*img, o);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!bytes.ok()) return fail(std::string(bytes.status().message()));
    if (auto s = mvhsi::writeFileAtomic(dst / rel, *bytes); !s.ok()) return fail(std::string(s.message()));
    std::printf("%-36s %8.2f MiB -> %8.2f MiB  encode %5.0f ms\n", rel.c_str(),
                double(fs::file_size(src / rel)) / (1 << 20), double(bytes->size()) / (1 << 20), ms);
    entry["bytes"] = bytes->size();
    entry["sha256"] = mvhsi::sha256Hex(*bytes);
  }
  if (auto s = mvhsi::writeFileAtomic(dst / "manifest.json", manifest.dump(2)); !s.ok())
    return fail(std::string(s.message()));
  return 0;
}
