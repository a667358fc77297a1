// SPDX-License-Identifier: Apache-2.0
// The seam between the simulated device backends (drivers/*/sim_*) and the simulated rig (sim/).
// Every sim backend of one rig shares one SimWorld: the light sources and the filter write the optical state
// into it, the cameras render through its SceneRenderer. Two renderers exist: SyntheticRenderer
// (deterministic test pattern, no physics) and RigRenderer (drivers/simulation/rig_renderer.h: the
// physically based mirror-tube and spectral renders of sim/).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/base/clock.h"
#include "core/base/status.h"
#include "drivers/common/spectrum.h"
#include "drivers/frame_camera/frame_camera.h"
#include "drivers/still_camera/still_camera.h"

namespace mvhsi::drivers::simulation {

// What reaches the spectral camera: light on the target, then (optionally) the tunable filter.
struct OpticalPath {
  std::optional<Passband> filter;  // set while a tunable filter is in the light path, tuned to its centre
  Spectrum illumination;           // sum of the emissions of every source that is on (relative power)
};

// What lies under the mirror tube: the loaded scene, or the white reference tile (Spectralon-like,
// ~99 % diffuse reflectance) the technician places for a white-reference capture.
enum class Target { Scene, WhiteReference };

struct StillRequest {
  StillSettings settings;
  cv::Size size;       // output image size (the camera's imageSize())
  Target target = Target::Scene;
  double scene_time_s = 0.0;  // seconds since the scene was loaded (time-varying scenes, e.g. occlusion)
  uint64_t seed = 0;          // noise realisation
};

struct SpectralRequest {
  OpticalPath path;
  FrameSettings settings;  // exposure, gain, binning, ROI, bit depth: the renderer applies all of them
  cv::Size sensor;         // full unbinned sensor size
  Target target = Target::Scene;
  double scene_time_s = 0.0;
  uint64_t seed = 0;
};

class SceneRenderer {
 public:
  virtual ~SceneRenderer() = default;

  virtual std::string name() const = 0;
  virtual std::vector<std::string> availableScenes() const = 0;
  // NotFound for an unknown scene, InvalidArgument for a bad parameter (naming it).
  virtual Status loadScene(const std::string& scene, const std::map<std::string, std::string>& params) = 0;
  virtual std::string sceneName() const = 0;

  // The DSLR shot through the mirror tube: CV_8UC3 (or CV_16UC3), B,G,R order, size request.size.
  virtual StatusOr<cv::Mat> renderStill(const StillRequest& request) = 0;
  // One CCD frame in digital numbers: CV_16UC1 of size roi/binning, values < 2^bit_depth, with shot, read and
  // dark noise for the requested exposure. A dark frame is a request whose illumination is zero.
  virtual StatusOr<cv::Mat> renderSpectral(const SpectralRequest& request) = 0;
};

// Shared, thread-safe state of one simulated rig.
class SimWorld {
 public:
  SimWorld(std::unique_ptr<SceneRenderer> renderer, const Clock& clock, uint64_t seed);

  // Light sources report what they emit (empty spectrum when off); the path's illumination is the sum.
  void setEmission(const std::string& source_id, const Spectrum& emitted);
  // The tunable filter reports its state; std::nullopt = no filter in the path.
  void setFilter(std::optional<Passband> filter);
  OpticalPath opticalPath() const;

  void setTarget(Target target);
  Target target() const;

  Status loadScene(const std::string& scene, const std::map<std::string, std::string>& params);
  // Seconds on the rig's clock since the current scene was loaded.
  double sceneTimeS() const;

  // Deterministic sequence of noise seeds (one per rendered frame).
  uint64_t nextSeed();

  SceneRenderer& renderer() { return *renderer_; }
  const Clock& clock() const { return clock_; }

 private:
  mutable std::mutex mutex_;
  std::unique_ptr<SceneRenderer> renderer_;
  const Clock& clock_;
  uint64_t seed_;
  std::map<std::string, Spectrum> emissions_;
  std::optional<Passband> filter_;
  Target target_ = Target::Scene;
  Clock::TimePoint scene_loaded_at_;
};

}  // namespace mvhsi::drivers::simulation
