// SPDX-License-Identifier: Apache-2.0
// Writes a rendered scene to disk (what `mvhsi sim render` does): per shot one capture directory in the
// project's capture format (docs/capture-format.md) plus ground truth, and the rig truth at the top.
//
//   OUT/rig_truth.json          TRUE rig parameters (sim/rig.h rigTruthJson)
//   OUT/scene.json              scene, resolved parameters, scene-level truth, list of shots
//   OUT/<shot>/manifest.json    mvhsi.capture/1 manifest (files with SHA-256)
//   OUT/<shot>/dslr/multiview.tiff
//   OUT/<shot>/spectral/band_<ii>_<nnn>nm.tiff, reference/white_…, reference/dark_…
//   OUT/<shot>/truth/shot.json  scalar truth (board pose + corners in every view, plane, cylinder, wound…)
//   OUT/<shot>/truth/dslr_{view_id,object_id}.tiff (u8), dslr_sto2.tiff (f32), dslr_{point,normal}.tiff
//                               (f32 × 3, x,y,z in the DSLR frame, mm; "full" truth only)
//   OUT/<shot>/truth/ccd_{sto2,thb,scatter}.tiff, ccd_{point,normal}.tiff, ccd_{view,object}_id.tiff,
//                               ccd_dslr_uv.tiff (f32 × 2: the DSLR pixel of the same surface point)
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "sim/scene_library.h"

namespace mvhsi::sim {

enum class TruthLevel { Full, Compact, None, Auto };

struct RenderOutputOptions {
  TruthLevel truth = TruthLevel::Auto;  // Auto: Full for ≤ 4 shots, Compact otherwise
  int spectral = -1;                    // -1: the scene's default, 0: no spectral frames, 1: render them
  uint64_t seed = 1;                    // noise seed (scene randomness is the `seed` parameter)
  std::function<void(const std::string&)> progress;  // optional log line per written shot
};

Status writeSceneRender(const SceneSetup& setup, const RenderOutputOptions& options,
                        const std::filesystem::path& out_dir);

}  // namespace mvhsi::sim
