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
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "core/base/status.h"
#include "drivers/common/spectrum.h"
#include "drivers/common/white_target.h"
#include "drivers/frame_camera/frame_camera.h"
#include "drivers/still_camera/still_camera.h"

namespace mvhsi::drivers::simulation {

// What reaches the spectral camera: light on the target, then (optionally) the tunable filter.
struct OpticalPath {
  std::optional<Passband> filter;  // set while a tunable filter is in the light path, tuned to its centre
  Spectrum illumination;           // sum of the emissions of every source that is on (relative power)
};

// What lies under the mirror tube (drivers/common/white_target.h): the loaded scene or the white tile.
using drivers::Target;

struct StillRequest {
  StillSettings settings;
  cv::Size size;  // output image size (the camera's imageSize())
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
  // The clock is only read (now(), for scene time and edge timestamps); sleeping is the devices' business.

  // Light sources report what they emit (empty spectrum when off); the path's illumination is the sum.
  // With `effective_at` in the future the previous emission stays in effect until then (switching time).
  void setEmission(const std::string& source_id, const Spectrum& emitted);
  void setEmission(const std::string& source_id, const Spectrum& emitted, Clock::TimePoint effective_at);
  // The tunable filter reports its state; std::nullopt = no filter in the path. With `effective_at` in the
  // future the previous passband stays in effect until then (settle time): a camera exposing before the
  // filter settled records the old band, as on the real rig.
  void setFilter(std::optional<Passband> filter);
  void setFilter(std::optional<Passband> filter, Clock::TimePoint effective_at);
  // Whether the filter is mounted in front of the spectral camera (OL490 mode removes it). Default true.
  // opticalPath() reports the filter only while it is mounted.
  void setFilterMounted(bool mounted);
  bool filterMounted() const;
  OpticalPath opticalPath() const;

  void setTarget(Target target);
  Target target() const;

  Status loadScene(const std::string& scene, const std::map<std::string, std::string>& params);
  // Seconds on the rig's clock since the current scene was loaded, not counting the time it was held.
  double sceneTimeS() const;
  // Holds the scene time still (a protocol run that pauses, is suspended or waits for the operator: the
  // simulated subject waits with it); releasing it continues from where it stood. Loading a scene while
  // held starts it held at 0.
  void holdSceneTime(bool hold);
  bool sceneTimeHeld() const;

  // Disturbances a test or a demo injects (the protocol runner's suspenders watch for them): stray room light
  // reaching the spectral camera, in DN per second of exposure at unit gain (dark frames see it too), and
  // the subject moving, as a shift of its image on the spectral camera to the right, in unbinned sensor
  // pixels. Both 0 by default; the CCD exposes them as its sim_ambient_dn_per_s and sim_subject_shift_px
  // properties.
  void setAmbientLight(double dn_per_s);
  double ambientLight() const;
  void setSubjectShift(double shift_px);
  double subjectShift() const;

  // Deterministic sequence of noise seeds (one per rendered frame).
  uint64_t nextSeed();

  // Render through the renderer, one call at a time (renderers need not be thread-safe; the DSLR live view
  // and a CCD frame may be requested from different threads).
  StatusOr<cv::Mat> renderStill(const StillRequest& request);
  StatusOr<cv::Mat> renderSpectral(const SpectralRequest& request);

  // A bus of digital edges between simulated devices: the simulated Trigger's output lines and a camera's
  // "exposure active" output publish edges here; a camera in hardware-trigger mode and the Trigger's input
  // lines consume them. Each line keeps a count of rising edges; a consumer remembers the count it has seen.
  void raiseEdge(const std::string& line, bool rising);
  uint64_t risingEdges(const std::string& line) const;
  // Timestamp (rig clock) of the n-th rising edge on `line` (n from 1); std::nullopt if not yet raised.
  std::optional<Clock::TimePoint> risingEdgeTime(const std::string& line, uint64_t n) const;

  SceneRenderer& renderer() { return *renderer_; }
  const Clock& clock() const { return clock_; }

 private:
  mutable std::mutex mutex_;
  std::mutex render_mutex_;
  std::unique_ptr<SceneRenderer> renderer_;
  const Clock& clock_;
  uint64_t seed_;
  template <typename T>
  struct Timed {  // a value that changes to `next` at `at`
    T current{};
    T next{};
    Clock::TimePoint at{};
    const T& value(Clock::TimePoint now) const { return now >= at ? next : current; }
    void set(const T& v, Clock::TimePoint now, Clock::TimePoint effective_at) {
      current = value(now);
      next = v;
      at = effective_at;
    }
  };
  std::map<std::string, Timed<Spectrum>> emissions_;
  Timed<std::optional<Passband>> filter_;
  bool filter_mounted_ = true;
  std::map<std::string, std::vector<Clock::TimePoint>> rising_edges_;
  Target target_ = Target::Scene;
  double ambient_dn_per_s_ = 0, subject_shift_px_ = 0;
  Clock::TimePoint scene_loaded_at_;
  std::optional<Clock::TimePoint> scene_held_since_;
};

}  // namespace mvhsi::drivers::simulation
