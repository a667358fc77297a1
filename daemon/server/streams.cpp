// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/streams.h"

#include <opencv2/imgcodecs.hpp>

namespace mvhsi::daemon {

namespace fs = std::filesystem;

namespace {

// How a stream that ends with event `e` ends.
grpc::Status finalStatus(const DaemonEvent& e) {
  return toGrpc(e.code, fmt::format("capture {}: {}", e.capture_id, e.error.empty() ? e.state : e.error));
}

}  // namespace

// ---- capture events

EventHub::Callback EventStream::callback() {
  return [this](const DaemonEvent& e) { onEvent(e); };
}

void EventStream::finalOnly(const std::vector<DaemonEvent>& events) {
  {
    std::lock_guard lock(mutex_);
    for (const DaemonEvent& e : events) push(toProto(e));
    closeWith(finalStatus(events.back()));
  }
  attach(0);
}

void EventStream::onEvent(const DaemonEvent& e) {
  std::lock_guard lock(mutex_);
  if (!accepting()) return;
  push(toProto(e));
  const bool last =
      (e.type == DaemonEvent::Type::CaptureFinished && !(include_processing_ && e.processing_follows)) ||
      (e.type == DaemonEvent::Type::ProcessingFinished && include_processing_);
  if (last) closeWith(finalStatus(e));
}

// ---- file download

FileStream::FileStream(fs::path path, uint64_t offset, std::string sha256)
    : path_(std::move(path)), sha_(std::move(sha256)) {
  in_.open(path_, std::ios::binary);
  std::error_code ec;
  total_ = fs::file_size(path_, ec);
  if (!in_ || ec) {
    Finish(grpc::Status(grpc::StatusCode::NOT_FOUND, "cannot open " + path_.string()));
    return;
  }
  if (offset > total_) {
    Finish(grpc::Status(grpc::StatusCode::OUT_OF_RANGE,
                        fmt::format("offset {} beyond the file's {} bytes", offset, total_)));
    return;
  }
  in_.seekg(std::streamoff(offset));
  offset_ = offset;
  next(true);
}

void FileStream::OnWriteDone(bool ok) {
  if (!ok) {
    Finish(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
    return;
  }
  next(false);
}

void FileStream::next(bool first) {
  if (offset_ >= total_ && !first) {
    Finish(grpc::Status::OK);
    return;
  }
  constexpr size_t kChunk = 1 << 20;
  std::string data(std::min<uint64_t>(kChunk, total_ - offset_), '\0');
  in_.read(data.data(), std::streamsize(data.size()));
  if (in_.gcount() != std::streamsize(data.size())) {
    Finish(grpc::Status(grpc::StatusCode::DATA_LOSS, "read error in " + path_.string()));
    return;
  }
  chunk_.Clear();
  chunk_.set_offset(offset_);
  chunk_.set_total_bytes(total_);
  if (first) chunk_.set_sha256(sha_);
  *chunk_.mutable_data() = std::move(data);
  offset_ += chunk_.data().size();
  StartWrite(&chunk_);
}

// ---- preview

PreviewStream::PreviewStream(PreviewHub& hub, const PreviewOptions& o, int jpeg_quality)
    : hub_(hub),
      max_frames_(o.max_frames),
      max_side_(o.max_side),
      png_(o.png),
      quality_(jpeg_quality),
      min_interval_(1.0 / o.fps) {
  std::lock_guard lock(mutex_);
  auto token = hub_.subscribe(o.source, o.fps,
                              [this](std::shared_ptr<const PreviewImage> img) { onFrame(std::move(img)); });
  if (!token.ok()) {
    finished_ = true;
    Finish(toGrpc(token.status()));
    return;
  }
  token_ = *token;
}

void PreviewStream::OnWriteDone(bool ok) {
  std::lock_guard lock(mutex_);
  writing_ = false;
  if (!ok) {
    end(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
    return;
  }
  if (max_frames_ > 0 && sent_ >= max_frames_) {
    end(grpc::Status::OK);
    return;
  }
  if (pending_) send(std::exchange(pending_, nullptr));
}

void PreviewStream::OnCancel() {
  std::lock_guard lock(mutex_);
  end(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"));
}

void PreviewStream::OnDone() {
  if (token_) hub_.unsubscribe(token_);
  delete this;
}

void PreviewStream::onFrame(std::shared_ptr<const PreviewImage> img) {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  const auto now = std::chrono::steady_clock::now();
  if (writing_) {
    pending_ = std::move(img);  // the client is slow: keep only the newest
    return;
  }
  if (now - last_ < min_interval_) return;
  send(std::move(img));
}

void PreviewStream::send(std::shared_ptr<const PreviewImage> img) {
  std::vector<uchar> buf;
  // The hub downscales to preview.max_side; a client may ask for less.
  const cv::Mat pixels = PreviewHub::toPreview(img->bgr8, 8, max_side_);
  try {
    cv::imencode(png_ ? ".png" : ".jpg", pixels, buf,
                 png_ ? std::vector<int>{} : std::vector<int>{cv::IMWRITE_JPEG_QUALITY, quality_});
  } catch (const cv::Exception& e) {
    end(grpc::Status(grpc::StatusCode::INTERNAL, std::string("preview encoding failed: ") + e.what()));
    return;
  }
  frame_.Clear();
  frame_.set_image(std::string(buf.begin(), buf.end()));
  frame_.set_format(png_ ? "png" : "jpeg");
  frame_.set_width(pixels.cols);
  frame_.set_height(pixels.rows);
  toProto(*img, &frame_);
  last_ = std::chrono::steady_clock::now();
  ++sent_;
  writing_ = true;
  StartWrite(&frame_);
}

void PreviewStream::end(const grpc::Status& st) {
  if (finished_) return;
  finished_ = true;
  Finish(st);
}

// ---- status

StatusBroadcaster::StatusBroadcaster(std::function<pb::DaemonStatus()> build) : build_(std::move(build)) {
  heartbeat_.store(std::chrono::steady_clock::now().time_since_epoch().count());
  thread_ = std::jthread([this](std::stop_token st) { loop(st); });
}

void StatusBroadcaster::stop() {
  thread_.request_stop();
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void StatusBroadcaster::add(StatusStream* s) {
  std::lock_guard lock(mutex_);
  streams_.insert(s);
}

void StatusBroadcaster::remove(StatusStream* s) {
  std::lock_guard lock(mutex_);
  streams_.erase(s);
}

double StatusBroadcaster::heartbeatAgeS() const {
  const auto then =
      std::chrono::steady_clock::time_point(std::chrono::steady_clock::duration(heartbeat_.load()));
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - then).count();
}

void StatusBroadcaster::loop(std::stop_token st) {
  while (!st.stop_requested()) {
    heartbeat_.store(std::chrono::steady_clock::now().time_since_epoch().count());
    {
      std::unique_lock lock(mutex_);
      if (!streams_.empty()) {
        pb::DaemonStatus s = build_();
        // What counts as a change: everything but the clock-driven fields.
        pb::DaemonStatus f = s;
        f.clear_uptime_s();
        f.clear_free_bytes();
        const std::string fp = f.SerializeAsString();
        for (StatusStream* stream : streams_) stream->offer(s, fp);
      }
      cv_.wait_for(lock, st, std::chrono::milliseconds(100), [] { return false; });
    }
  }
  std::lock_guard lock(mutex_);
  for (StatusStream* stream : streams_) stream->shutdown();
}

StatusStream::StatusStream(StatusBroadcaster& b, double interval_s, pb::DaemonStatus first) : b_(b) {
  interval_ = std::chrono::duration<double>(interval_s <= 0 ? 1.0 : std::max(0.1, interval_s));
  {
    std::lock_guard lock(mutex_);
    send(std::move(first));
  }
  b_.add(this);  // outside our lock: the broadcaster locks itself, then us
}

void StatusStream::offer(const pb::DaemonStatus& s, const std::string& fingerprint) {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  const auto now = std::chrono::steady_clock::now();
  if (fingerprint == last_fingerprint_ && now - last_sent_ < interval_) return;
  last_fingerprint_ = fingerprint;
  if (writing_) {
    pending_ = s;
    return;
  }
  send(s);
}

void StatusStream::OnWriteDone(bool ok) {
  std::lock_guard lock(mutex_);
  writing_ = false;
  if (!ok) {
    end(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
    return;
  }
  if (pending_) {
    pb::DaemonStatus s = std::move(*pending_);
    pending_.reset();
    send(std::move(s));
  }
}

void StatusStream::OnCancel() {
  std::lock_guard lock(mutex_);
  end(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"));
}

void StatusStream::OnDone() {
  b_.remove(this);  // waits for an offer() in progress
  delete this;
}

void StatusStream::shutdown() {
  std::lock_guard lock(mutex_);
  end(grpc::Status(grpc::StatusCode::UNAVAILABLE, "the daemon is shutting down"));
}

void StatusStream::send(pb::DaemonStatus s) {
  current_ = std::move(s);
  last_sent_ = std::chrono::steady_clock::now();
  writing_ = true;
  StartWrite(&current_);
}

void StatusStream::end(const grpc::Status& st) {
  if (finished_) return;
  finished_ = true;
  Finish(st);
}

}  // namespace mvhsi::daemon
