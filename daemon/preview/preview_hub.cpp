// SPDX-License-Identifier: Apache-2.0
#include "daemon/preview/preview_hub.h"

#include <opencv2/imgproc.hpp>

#include "core/capture/manifest.h"

namespace mvhsi::daemon {

using namespace std::chrono_literals;

struct PreviewHub::CaptureFrame {
  cv::Mat pixels;
  int bit_depth = 8;
  double wavelength_nm = 0;
  std::string capture_id;
};

struct PreviewHub::Source {
  PreviewSourceKind kind;
  std::map<uint64_t, std::pair<double, Callback>> subscribers;  // token → (fps, callback)
  std::jthread thread;
  uint64_t index = 0;
  std::optional<CaptureFrame> capture_frame;  // queued for the thread
  int delivering = 0;                         // callbacks running outside the lock
};

PreviewHub::PreviewHub(DeviceManager& devices, PreviewConfig config, Clock& clock,
                       std::shared_ptr<spdlog::logger> logger)
    : devices_(devices), config_(config), clock_(clock), log_(std::move(logger)) {}

PreviewHub::~PreviewHub() { stop(); }

void PreviewHub::stop() {
  {
    std::lock_guard lock(mutex_);
    stopped_ = true;
    for (auto& [k, s] : sources_) s->thread.request_stop();
  }
  changed_.notify_all();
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
  std::unique_lock lock(mutex_);
  for (auto& [k, s] : sources_) {
    if (s->subscribers.erase(token) == 0) continue;
    // Its callback may be running on the source's thread: the caller is about to free what it uses.
    if (s->thread.get_id() != std::this_thread::get_id())
      changed_.wait(lock, [&] { return s->delivering == 0; });
  }
}

void PreviewHub::deliver(Source& s, std::shared_ptr<const PreviewImage> image,
                         std::unique_lock<std::mutex>& lock) {
  std::vector<Callback> callbacks;
  for (auto& [token, sub] : s.subscribers) callbacks.push_back(sub.second);
  ++s.delivering;
  lock.unlock();
  for (const Callback& c : callbacks) c(image);
  lock.lock();
  --s.delivering;
  changed_.notify_all();
}

void PreviewHub::publishCaptureFrame(const std::string& capture_id, bool from_dslr, double wavelength_nm,
                                     const cv::Mat& image) {
  {
    std::lock_guard lock(mutex_);
    auto it = sources_.find(from_dslr ? PreviewSourceKind::Dslr : PreviewSourceKind::Ccd);
    if (it == sources_.end() || it->second->subscribers.empty()) return;
    const int bits =
        from_dslr ? (image.depth() == CV_16U ? 16 : 8) : devices_.rig().ccd()->settings().bit_depth;
    // A copy: the sequencer owns its buffer and goes on with it.
    it->second->capture_frame = CaptureFrame{
        .pixels = image.clone(), .bit_depth = bits, .wavelength_nm = wavelength_nm, .capture_id = capture_id};
  }
  changed_.notify_all();
}

std::shared_ptr<PreviewImage> PreviewHub::toImage(Source& s, CaptureFrame frame) {
  auto img = std::make_shared<PreviewImage>();
  img->bgr8 = toPreview(frame.pixels, frame.bit_depth, config_.max_side);
  img->source = s.kind;
  img->time = capture::formatUtc(clock_.wallNow());
  img->wavelength_nm = frame.wavelength_nm;
  img->capture_id = std::move(frame.capture_id);
  return img;
}

// A live-view frame when no capture holds the cameras (nullptr otherwise or on failure).
std::shared_ptr<PreviewImage> PreviewHub::liveFrame(Source& s, std::stop_token stop) {
  if (devices_.captureActive() || !devices_.acquisition().tryAcquire()) return nullptr;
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
  if (!frame.ok()) {
    if (frame.status().code() != absl::StatusCode::kAborted)
      log_->debug("preview: {}", messageOf(frame.status()));
    return nullptr;
  }
  return toImage(s, CaptureFrame{.pixels = *frame, .bit_depth = bits, .wavelength_nm = 0, .capture_id = ""});
}

void PreviewHub::produce(Source& s, std::stop_token stop) {
  auto period = [&]() -> Clock::Duration {  // mutex_ held
    double fps = 0.1;
    for (auto& [t, sub] : s.subscribers) fps = std::max(fps, sub.first);
    return std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double>(1.0 / fps));
  };
  std::unique_lock lock(mutex_);
  Clock::TimePoint next = clock_.now();
  while (!stop.stop_requested()) {
    if (s.subscribers.empty()) {
      // Nobody watches: end the thread; the next subscriber starts a new one.
      s.capture_frame.reset();
      s.thread.detach();
      return;
    }
    if (s.capture_frame) {
      CaptureFrame frame = std::move(*std::exchange(s.capture_frame, std::nullopt));
      lock.unlock();
      auto img = toImage(s, std::move(frame));
      lock.lock();
      img->index = ++s.index;  // not yet shared: no one else sees it
      deliver(s, img, lock);
      continue;
    }
    if (clock_.now() >= next) {
      next = clock_.now() + period();
      lock.unlock();
      // A capture owns the cameras: its frames arrive through publishCaptureFrame.
      std::shared_ptr<PreviewImage> img = liveFrame(s, stop);
      lock.lock();
      if (img) {
        img->index = ++s.index;
        deliver(s, img, lock);
      }
      continue;
    }
    // Until the next live frame is due, woken at once by a capture frame or stop. The slice is real time:
    // the clock may be scaled, and a capture's frames must not wait for a slow live-view rate.
    const auto remaining = std::chrono::duration_cast<std::chrono::nanoseconds>(next - clock_.now());
    changed_.wait_for(lock, stop, std::clamp<std::chrono::nanoseconds>(remaining, 0ns, 20ms),
                      [&] { return s.capture_frame.has_value(); });
  }
}

}  // namespace mvhsi::daemon
