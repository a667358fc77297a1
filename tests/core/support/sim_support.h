// SPDX-License-Identifier: Apache-2.0
// Renders of the simulated rig (sim/, the sim engineer's library) for the 3-D core's acceptance tests, made
// in-process and cached for the life of the test binary (several tests use the same shots), and the rig's
// truth as a views::Rig (to separate reconstruction errors from calibration errors).
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "core/views/rig.h"

namespace mvhsi::testing {

struct SimShot {
  std::string label;
  cv::Mat image;         // CV_8UC3 (sRGB) like the DSLR writes
  nlohmann::json truth;  // the shot's scalar truth (board pose and corners, plane, cylinder, wound…)
  cv::Mat view_id;       // CV_8U per pixel (sim/mirror_tube.h ids), when truth maps were asked for
  cv::Mat object_id;     // CV_8U, 0 = background
  cv::Mat point;         // CV_32FC3 hit point, mm (NaN = none)
};

struct SimScene {
  nlohmann::json rig_truth;  // sim::rigTruthJson
  nlohmann::json scene_truth;
  std::vector<SimShot> shots;
};

// The "clean renders": no defocus, lens blur or diffraction, no specular highlights; sensor noise
// (~1.5 DN at white), vignetting and board grain stay on.
std::map<std::string, std::string> cleanParams();
// The same rig at 1/factor resolution (pixel pitch × factor, principal-point offsets ÷ factor).
std::map<std::string, std::string> scaledParams(double factor);
std::map<std::string, std::string> merged(std::map<std::string, std::string> a,
                                          const std::map<std::string, std::string>& b);

// Renders every shot of `scene` (cached by scene + parameters + truth flag + seed within this process).
StatusOr<const SimScene*> renderSimScene(const std::string& scene,
                                         const std::map<std::string, std::string>& params, bool truth_maps,
                                         uint64_t seed = 1);

// SHA-256 over the names and contents of every file under `dirs` of $MVHSI_SOURCE_DIR (cache keys that
// survive rebuilds and commits elsewhere); without a source tree, the running program's size and time.
std::string sourceTreeHash(const std::vector<std::string>& dirs);

// The truth rig: camera, mirror planes, tube far end; layout computed like a calibrated rig's.
StatusOr<views::Rig> rigFromSimTruth(const nlohmann::json& rig_truth, double z_min_mm, double z_max_mm);

}  // namespace mvhsi::testing
