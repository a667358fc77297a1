// SPDX-License-Identifier: Apache-2.0
// Checks that the TIFFs and PLYs under a directory open in common tools: each TIFF is compared with OpenCV's
// cv::imread, and what the project's readers decode is dumped as raw arrays for
// tests/tools/read_with_common_tools.py (tifffile, meshio), run by the caller with the manifest written here.
#pragma once

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/io/ply.h"
#include "core/io/tiff.h"

namespace mvhsi::testing {

struct ForeignReadCheck {
  std::vector<std::string> failures;  // files that cv::imread or our readers decode differently
  std::filesystem::path manifest;     // for read_with_common_tools.py
  int tiffs = 0, plys = 0;
};

namespace foreign_detail {

inline std::string dtypeOf(int depth) {
  switch (depth) {
    case CV_8U:
      return "<u1";
    case CV_16U:
      return "<u2";
    case CV_32F:
      return "<f4";
    default:
      return "<f8";
  }
}

inline bool sameBits(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  return true;
}

inline void dump(const std::filesystem::path& path, const void* data, size_t bytes) {
  std::ofstream(path, std::ios::binary)
      .write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes));
}

template <typename T>
nlohmann::json dumpVector(const std::filesystem::path& path, const std::vector<T>& v,
                          const std::string& dtype, nlohmann::json shape) {
  dump(path, v.data(), v.size() * sizeof(T));
  return {{"bin", path.string()}, {"dtype", dtype}, {"shape", shape}};
}

inline nlohmann::json plyEntry(const std::filesystem::path& file, const io::PlyData& ply,
                               const std::filesystem::path& out) {
  const size_t n = ply.vertexCount();
  nlohmann::json e = {{"ply", file.string()}};
  std::vector<float> xyz;
  for (const auto& p : ply.positions) xyz.insert(xyz.end(), {p[0], p[1], p[2]});
  e["points"] = dumpVector(out.string() + ".xyz", xyz, "<f4", {n, 3});
  std::vector<int32_t> faces;
  for (const auto& f : ply.faces) faces.insert(faces.end(), {f[0], f[1], f[2]});
  e["faces"] = dumpVector(out.string() + ".faces", faces, "<i4", {ply.faces.size(), 3});
  nlohmann::json props = nlohmann::json::object();
  for (int c = 0; c < 3 && !ply.colors.empty(); ++c) {
    static constexpr const char* kRgb[] = {"red", "green", "blue"};
    std::vector<uint8_t> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = ply.colors[i][2 - c];  // B,G,R in memory
    props[kRgb[c]] = dumpVector(out.string() + "." + kRgb[c], v, "<u1", {n});
  }
  for (const io::PlyProperty& p : ply.properties) {
    const std::string bin = out.string() + "." + p.name;
    if (p.type == io::PlyType::kUInt8) {
      std::vector<uint8_t> v(p.values.begin(), p.values.end());
      props[p.name] = dumpVector(bin, v, "<u1", {n});
    } else if (p.type == io::PlyType::kUInt16) {
      std::vector<uint16_t> v(p.values.begin(), p.values.end());
      props[p.name] = dumpVector(bin, v, "<u2", {n});
    } else {
      props[p.name] = dumpVector(bin, p.values, "<f4", {n});
    }
  }
  e["properties"] = props;
  return e;
}

}  // namespace foreign_detail

// Every .tif/.tiff and .ply under `dir`; dumps go to `work`. `compressed`: the TIFFs must be compressed.
inline ForeignReadCheck prepareForeignReadCheck(const std::filesystem::path& dir,
                                                const std::filesystem::path& work, bool compressed) {
  namespace fs = std::filesystem;
  using namespace foreign_detail;
  ForeignReadCheck check;
  fs::create_directories(work);
  nlohmann::json manifest = {{"tiffs", nlohmann::json::array()}, {"plys", nlohmann::json::array()}};
  int index = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    const fs::path out = work / std::to_string(index++);
    if (ext == ".tif" || ext == ".tiff") {
      auto ours = io::readTiff(e.path());  // B,G,R like cv::imread
      const cv::Mat cv_read = cv::imread(e.path().string(), cv::IMREAD_UNCHANGED);
      if (!ours.ok() || !sameBits(*ours, cv_read)) {
        check.failures.push_back(e.path().string() + ": cv::imread decodes it differently");
        continue;
      }
      auto file_order = io::readTiff(e.path(), io::TiffReadOptions{.channels = io::TiffChannels::kData});
      const cv::Mat m = file_order->isContinuous() ? *file_order : file_order->clone();
      dump(out, m.data, m.total() * m.elemSize());
      manifest["tiffs"].push_back({{"tiff", e.path().string()},
                                   {"bin", out.string()},
                                   {"dtype", dtypeOf(m.depth())},
                                   {"shape", {m.rows, m.cols, m.channels()}},
                                   {"compressed", compressed}});
      ++check.tiffs;
    } else if (ext == ".ply") {
      auto ply = io::readPly(e.path());
      if (!ply.ok()) {
        check.failures.push_back(e.path().string() + ": " + std::string(ply.status().message()));
        continue;
      }
      manifest["plys"].push_back(plyEntry(e.path(), *ply, out));
      ++check.plys;
    }
  }
  check.manifest = work / "manifest.json";
  std::ofstream(check.manifest) << manifest.dump(1);
  return check;
}

}  // namespace mvhsi::testing
