// SPDX-License-Identifier: Apache-2.0
#include "daemon/preview/preview_hub.h"

#include <opencv2/imgproc.hpp>

#include "core/capture/manifest.h"

namespace mvhsi::daemon {

struct PreviewHub::Source {
  PreviewSourceKind kind;
  std::map<uint64_t, std::pair<double, Callback>> subscribers;  // token → (fps, callback)
  std::jthread thread;
  uint64_t index = 0;
};

PreviewHub::PreviewHub(DeviceManager& devices, PreviewConfig config, Clock& clock,
                       std::shared_ptr<spdlog::logger> logger)
    : devices_(devices), config_(config), clock_(clock), log_(std::move(logger)) {}

PreviewHub::~PreviewHub() { stop(); }

void PreviewHub::stop() {
  std::map<PreviewSourceKind, std::unique_ptr<Source>> sources;
  {
    std::lock_guard lock(mutex_);
    stopped_ = true;
    for (auto& [k, s] : sources_) s->thread.request_stop();
  }
  for (auto& [k, s] : sources_)
    if (s->thread.joinable()) s->thread.join();
}

cv::Mat PreviewHub::toPreview(const cv::Mat& image, int bit_depth, int max_side) {
  cv::Mat small = image;
  const int longest = std::max(image.cols, image.rows);
  if (longest > max_side) {
    const double f = double(max_side) / longest;
    cv::resize(image, small, cv::Size(std::max(1, int(image.cols * f)), std::max(1, int(image.rows * f))), 0,
               0, cv::INTER_AREA);
  }
  if (small.depth() == CV_8U) return small.clone();
  cv::Mat out;
  const int bits = bit_depth > 8 ? bit_depth : 16;
  small.convertTo(out, CV_8U, 1.0 / double(1 << (bits - 8)));
  return out;
}

StatusOr<uint64_t> PreviewHub::subscribe(PreviewSourceKind kind, double fps, Callback callback) {
  if (kind == PreviewSourceKind::Dslr && !devices_.rig().dslr())
    return absl::FailedPreconditionError("this rig has no DSLR ('dslr' device) to preview");
  if (kind == PreviewSourceKind::Ccd && !devices_.rig().ccd())
    return absl::FailedPreconditionError("this rig has no CCD ('ccd' device) to preview");
  std::lock_guard lock(mutex_);
  if (stopped_) return absl::UnavailableError("the daemon is shutting down");
  auto& s = sources_[kind];
  if (!s) {
    s = std::make_unique<Source>();
    s->kind = kind;
  }
  const uint64_t token = next_token_++;
  s->subscribers[token] = {std::clamp(fps, 0.1, config_.max_fps), std::move(callback)};
  if (!s->thread.joinable()) {
    Source* raw = s.get();
    s->thread = std::jthread([this, raw](std::stop_token st) { produce(*raw, st); });
  }
  return token;
}

void PreviewHub::unsubscribe(uint64_t token) {
  std::lock_guard lock(mutex_);
  for (auto& [k, s] : sources_) s->subscribers.erase(token);
}

void PreviewHub::publish(Source& s, std::shared_ptr<const PreviewImage> image) {
  // Called with mutex_ held.
  for (auto& [token, sub] : s.subscribers) sub.second(image);
}

void PreviewHub::publishCaptureFrame(const std::string& capture_id, bool from_dslr, double wavelength_nm,
                                     const cv::Mat& image) {
  std::lock_guard lock(mutex_);
  auto it = sources_.find(from_dslr ? PreviewSourceKind::Dslr : PreviewSourceKind::Ccd);
  if (it == sources_.end() || it->second->subscribers.empty()) return;
  auto img = std::make_shared<PreviewImage>();
  const int bits =
      from_dslr ? (image.depth() == CV_16U ? 16 : 8) : devices_.rig().ccd()->settings().bit_depth;
  img->bgr8 = toPreview(image, bits, config_.max_side);
  img->source = it->first;
  img->index = ++it->second->index;
  img->time = capture::formatUtc(clock_.wallNow());
  img->wavelength_nm = wavelength_nm;
  img->capture_id = capture_id;
  publish(*it->second, img);
}

void PreviewHub::produce(Source& s, std::stop_token stop) {
  auto nextPeriod = [&]() -> Clock::Duration {
    std::lock_guard lock(mutex_);
    double fps = 0.1;
    for (auto& [t, sub] : s.subscribers) fps = std::max(fps, sub.first);
    return std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double>(1.0 / fps));
  };
  while (!stop.stop_requested()) {
    {
      std::lock_guard lock(mutex_);
      if (s.subscribers.empty()) {
        // Nobody watches: end the thread; the next subscriber starts a new one.
        s.thread.detach();
        return;
      }
    }
    const Clock::TimePoint next = clock_.now() + nextPeriod();
    // A capture owns the cameras: its frames arrive through publishCaptureFrame.
    if (!devices_.captureActive() && devices_.acquisition().tryAcquire()) {
      StatusOr<cv::Mat> frame = absl::UnknownError("no frame");
      int bits = 8;
      if (s.kind == PreviewSourceKind::Dslr) {
        frame = devices_.rig().dslr()->liveViewFrame(config_.max_side);
      } else {
        auto* ccd = devices_.rig().ccd();
        const drivers::FrameSettings set = ccd->settings();
        bits = set.bit_depth;
        auto f = ccd->snap(std::chrono::duration_cast<std::chrono::nanoseconds>(
                               std::chrono::duration<double>(set.exposure_s + 2.0)),
                           stop);
        frame = f.ok() ? StatusOr<cv::Mat>(f->pixels) : StatusOr<cv::Mat>(f.status());
      }
      devices_.acquisition().release();
      if (frame.ok()) {
        auto img = std::make_shared<PreviewImage>();
        img->bgr8 = toPreview(*frame, bits, config_.max_side);
        img->source = s.kind;
        img->time = capture::formatUtc(clock_.wallNow());
        std::lock_guard lock(mutex_);
        img->index = ++s.index;
        publish(s, img);
      } else if (frame.status().code() != absl::StatusCode::kAborted) {
        log_->debug("preview: {}", messageOf(frame.status()));
      }
    }
    clock_.sleepUntil(next, stop);
  }
}

}  // namespace mvhsi::daemon
