// SPDX-License-Identifier: Apache-2.0
// Wavefront OBJ export of a triangle mesh (positions, optional normals and per-vertex colour as the common
// "v x y z r g b" extension). Custom properties have no place in OBJ; use PLY for those.
#pragma once

#include <filesystem>

#include "core/base/status.h"
#include "core/io/ply.h"

namespace mvhsi::io {

// Writes `data` (PlyData's positions, normals, colors, faces) atomically as OBJ.
Status writeObj(const std::filesystem::path& path, const PlyData& data);

}  // namespace mvhsi::io
