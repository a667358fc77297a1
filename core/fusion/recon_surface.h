// SPDX-License-Identifier: Apache-2.0
// The SurfaceProvider of `mvhsi fuse` backed by core/recon: reads the rig calibration, reconstructs the capture's
// DSLR shot, writes the reconstruction's own outputs (depth/confidence/spread TIFF, cloud/mesh PLY, its
// results.json) into <out>/reconstruction/, and hands fusion the mesh (or the cloud when no triangles could be
// formed), the centre camera and the centre-view image. A rig file that also carries a 3×3
// `ccd_to_centre_homography` supplies the stored CCD → centre-view transform.
#pragma once

#include "core/base/clock.h"
#include "core/fusion/fuse_capture.h"
#include "core/recon/reconstructor.h"

namespace mvhsi::fusion {

// `clock` must outlive the provider.
SurfaceProvider reconstructionProvider(const recon::ReconstructionOptions& options, const Clock& clock);

}  // namespace mvhsi::fusion
