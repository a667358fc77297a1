// SPDX-License-Identifier: Apache-2.0
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "drivers/simulation/scene_renderer.h"

namespace mvhsi::drivers::simulation {

SimWorld::SimWorld(std::unique_ptr<SceneRenderer> renderer, const Clock& clock, uint64_t seed)
    : renderer_(std::move(renderer)), clock_(clock), seed_(seed), scene_loaded_at_(clock.now()) {}

void SimWorld::setEmission(const std::string& source_id, const Spectrum& emitted) {
  setEmission(source_id, emitted, clock_.now());
}

void SimWorld::setEmission(const std::string& source_id, const Spectrum& emitted,
                           Clock::TimePoint effective_at) {
  std::lock_guard lock(mutex_);
  emissions_[source_id].set(emitted, clock_.now(), effective_at);
}

void SimWorld::setFilter(std::optional<Passband> filter) { setFilter(filter, clock_.now()); }

void SimWorld::setFilter(std::optional<Passband> filter, Clock::TimePoint effective_at) {
  std::lock_guard lock(mutex_);
  filter_.set(filter, clock_.now(), effective_at);
}

void SimWorld::setFilterMounted(bool mounted) {
  std::lock_guard lock(mutex_);
  filter_mounted_ = mounted;
}

bool SimWorld::filterMounted() const {
  std::lock_guard lock(mutex_);
  return filter_mounted_;
}

OpticalPath SimWorld::opticalPath() const {
  std::lock_guard lock(mutex_);
  OpticalPath path;
  const Clock::TimePoint now = clock_.now();
  if (filter_mounted_) path.filter = filter_.value(now);
  std::vector<const Spectrum*> on;
  for (const auto& [id, timed] : emissions_)
    if (!timed.value(now).empty()) on.push_back(&timed.value(now));
  if (on.empty()) return path;
  // Sum every source on a common 1 nm grid spanning all of them.
  double lo = 1e9, hi = -1e9;
  for (const Spectrum* s : on) {
    lo = std::min(lo, s->start_nm);
    hi = std::max(hi, s->endNm());
  }
  lo = std::floor(lo);
  hi = std::ceil(hi);
  path.illumination.start_nm = lo;
  path.illumination.step_nm = 1.0;
  path.illumination.values.assign(static_cast<size_t>(hi - lo) + 1, 0.0);
  for (const Spectrum* s : on)
    for (size_t i = 0; i < path.illumination.values.size(); ++i)
      path.illumination.values[i] += s->at(lo + double(i));
  return path;
}

void SimWorld::setTarget(Target target) {
  std::lock_guard lock(mutex_);
  target_ = target;
}

Target SimWorld::target() const {
  std::lock_guard lock(mutex_);
  return target_;
}

Status SimWorld::loadScene(const std::string& scene, const std::map<std::string, std::string>& params) {
  std::lock_guard render(render_mutex_);
  MVHSI_RETURN_IF_ERROR(renderer_->loadScene(scene, params));
  std::lock_guard lock(mutex_);
  scene_loaded_at_ = clock_.now();
  if (scene_held_since_) scene_held_since_ = scene_loaded_at_;
  return OkStatus();
}

double SimWorld::sceneTimeS() const {
  std::lock_guard lock(mutex_);
  const Clock::TimePoint now = scene_held_since_ ? *scene_held_since_ : clock_.now();
  return std::chrono::duration<double>(now - scene_loaded_at_).count();
}

void SimWorld::holdSceneTime(bool hold) {
  std::lock_guard lock(mutex_);
  if (hold == scene_held_since_.has_value()) return;
  const Clock::TimePoint now = clock_.now();
  if (hold) {
    scene_held_since_ = now;
  } else {
    scene_loaded_at_ += now - *scene_held_since_;  // the held interval does not count
    scene_held_since_.reset();
  }
}

bool SimWorld::sceneTimeHeld() const {
  std::lock_guard lock(mutex_);
  return scene_held_since_.has_value();
}

uint64_t SimWorld::nextSeed() {
  std::lock_guard lock(mutex_);
  // SplitMix64: a well-mixed deterministic sequence from the configured seed.
  uint64_t z = (seed_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

void SimWorld::setAmbientLight(double dn_per_s) {
  std::lock_guard lock(mutex_);
  ambient_dn_per_s_ = std::max(0.0, dn_per_s);
}

double SimWorld::ambientLight() const {
  std::lock_guard lock(mutex_);
  return ambient_dn_per_s_;
}

void SimWorld::setSubjectShift(double shift_px) {
  std::lock_guard lock(mutex_);
  subject_shift_px_ = shift_px;
}

double SimWorld::subjectShift() const {
  std::lock_guard lock(mutex_);
  return subject_shift_px_;
}

namespace {

// Everything in the frame moves right by `px` (edge pixels repeat).
void shiftImage(cv::Mat& image, double px) {
  if (px == 0 || image.empty()) return;
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, px, 0, 1, 0);
  cv::Mat out;
  cv::warpAffine(image, out, m, image.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  image = out;
}

}  // namespace

StatusOr<cv::Mat> SimWorld::renderStill(const StillRequest& request) {
  std::lock_guard render(render_mutex_);
  return renderer_->renderStill(request);
}

StatusOr<cv::Mat> SimWorld::renderSpectral(const SpectralRequest& request) {
  double ambient = 0, shift = 0;
  {
    std::lock_guard lock(mutex_);
    ambient = ambient_dn_per_s_;
    shift = subject_shift_px_;
  }
  std::lock_guard render(render_mutex_);
  auto frame = renderer_->renderSpectral(request);
  if (!frame.ok()) return frame;
  const int binning = std::max(1, request.settings.binning);
  if (shift != 0 && request.target == Target::Scene) shiftImage(*frame, shift / binning);
  if (ambient > 0) {
    // Binned pixels sum the charge of binning² sensor pixels.
    const double dn = ambient * request.settings.exposure_s * request.settings.gain * binning * binning;
    const double max_dn = std::ldexp(1.0, request.settings.bit_depth) - 1;
    cv::Mat f;
    frame->convertTo(f, CV_64F);
    f += dn;
    cv::min(f, max_dn, f);
    f.convertTo(*frame, CV_16U);
  }
  return frame;
}

void SimWorld::raiseEdge(const std::string& line, bool rising) {
  if (!rising) return;  // consumers trigger on rising edges only
  std::lock_guard lock(mutex_);
  rising_edges_[line].push_back(clock_.now());
}

uint64_t SimWorld::risingEdges(const std::string& line) const {
  std::lock_guard lock(mutex_);
  auto it = rising_edges_.find(line);
  return it == rising_edges_.end() ? 0 : it->second.size();
}

std::optional<Clock::TimePoint> SimWorld::risingEdgeTime(const std::string& line, uint64_t n) const {
  std::lock_guard lock(mutex_);
  auto it = rising_edges_.find(line);
  if (it == rising_edges_.end() || n == 0 || n > it->second.size()) return std::nullopt;
  return it->second[n - 1];
}

}  // namespace mvhsi::drivers::simulation
