// SPDX-License-Identifier: Apache-2.0
// PLY (Stanford polygon format) reading and writing for point clouds and triangle meshes: positions,
// optional normals and colours, any number of custom per-vertex float properties (confidence, spread,
// sto2, …), triangles. Binary little-endian (default, compact) and ASCII (human-readable) are written;
// ASCII, binary little- and big-endian are read, with any scalar property type.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::io {

enum class PlyFormat { kBinaryLittleEndian, kAscii };

// How a custom property is stored in the file: float32; uchar for small integer values (flags, counts,
// colour channels) or uint16 for pixel coordinates, both rounded and clamped to the type's range when
// written (NaN is written as 0). An integer-valued layer in the narrowest type that holds it exactly.
enum class PlyType { kFloat32, kUInt8, kUInt16 };

// One custom per-vertex property (name must be a PLY identifier: [A-Za-z_][A-Za-z0-9_]*).
struct PlyProperty {
  std::string name;
  std::vector<float> values;  // one per vertex
  PlyType type = PlyType::kFloat32;
};

// Vertex and face data of one PLY file. Lengths are in the caller's units (the 3-D core uses mm).
// `normals` and `colors` are either empty or have one entry per vertex. Colours are B,G,R in memory like
// every cv::Mat in the project; the file stores red, green, blue.
struct PlyData {
  std::vector<cv::Vec3f> positions;
  std::vector<cv::Vec3f> normals;
  std::vector<cv::Vec3b> colors;
  std::vector<PlyProperty> properties;  // written in this order after the standard properties
  std::vector<cv::Vec3i> faces;         // triangles (0-based vertex indices); empty for a point cloud
  std::vector<std::string> comments;    // "comment" header lines (no newlines)

  size_t vertexCount() const { return positions.size(); }
  // The property named `name`, or nullptr.
  const PlyProperty* property(std::string_view name) const;
  PlyProperty* property(std::string_view name);
  // Adds (or replaces) a property; InvalidArgument if the size or name is wrong.
  Status setProperty(std::string name, std::vector<float> values, PlyType type = PlyType::kFloat32);
};

// Checks sizes, names and face indices; InvalidArgument says which array is wrong.
Status validatePly(const PlyData& data);

// Writes `data` atomically (temp file, fsync, rename). NaN coordinates are written as they are.
Status writePly(const std::filesystem::path& path, const PlyData& data,
                PlyFormat format = PlyFormat::kBinaryLittleEndian);

// Reads a PLY file. x,y,z → positions; nx,ny,nz → normals; red,green,blue (uchar, or float 0..1) →
// colors; every other scalar vertex property → a custom property (kUInt8 / kUInt16 when the file stores it as
// uchar / ushort or uint16, else kFloat32). Faces with more than three
// vertices are fan-triangulated; other elements are skipped. InvalidArgument for a malformed header,
// DataLoss for a truncated or corrupt body, NotFound if the file does not exist.
StatusOr<PlyData> readPly(const std::filesystem::path& path);

}  // namespace mvhsi::io
