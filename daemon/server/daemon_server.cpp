// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/daemon_server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "mvhsi/v1/captures.grpc.pb.h"
#include "mvhsi/v1/daemon.grpc.pb.h"
#include "mvhsi/v1/devices.grpc.pb.h"
#include "mvhsi/v1/preview.grpc.pb.h"
#include "mvhsi/v1/scenes.grpc.pb.h"
#include "mvhsi/version.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;
namespace pb = ::mvhsi::v1;
using grpc::CallbackServerContext;
using grpc::ServerUnaryReactor;

grpc::Status toGrpc(const Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), messageOf(status));
}

namespace {

ServerUnaryReactor* finish(CallbackServerContext* ctx, const Status& st) {
  auto* r = ctx->DefaultReactor();
  r->Finish(toGrpc(st));
  return r;
}

// ---- conversions
// -------------------------------------------------------------------------------------------

void toProto(const drivers::PropertyValue& v, pb::PropertyValue* out) {
  std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, bool>)
          out->set_bool_value(x);
        else if constexpr (std::is_same_v<T, int64_t>)
          out->set_int_value(x);
        else if constexpr (std::is_same_v<T, double>)
          out->set_double_value(x);
        else
          out->set_string_value(x);
      },
      v);
}

std::optional<drivers::PropertyValue> fromProto(const pb::PropertyValue& v) {
  switch (v.value_case()) {
    case pb::PropertyValue::kBoolValue:
      return drivers::PropertyValue(v.bool_value());
    case pb::PropertyValue::kIntValue:
      return drivers::PropertyValue(int64_t(v.int_value()));
    case pb::PropertyValue::kDoubleValue:
      return drivers::PropertyValue(v.double_value());
    case pb::PropertyValue::kStringValue:
      return drivers::PropertyValue(v.string_value());
    default:
      return std::nullopt;
  }
}

void toProto(const PropertySnapshot& p, pb::Property* out) {
  const auto& d = p.descriptor;
  out->set_name(d.name);
  out->set_type(std::string(drivers::toString(d.type)));
  out->set_unit(d.unit);
  out->set_description(d.description);
  out->set_read_only(d.read_only);
  if (d.min) out->set_min(*d.min);
  if (d.max) out->set_max(*d.max);
  for (const auto& a : d.allowed_values) out->add_allowed_values(a);
  out->set_settable_while_busy(d.settable_while_busy);
  if (p.value) toProto(*p.value, out->mutable_value());
  out->set_error(p.error);
}

void toProto(const DeviceSnapshot& s, pb::Device* out) {
  out->set_role(s.role);
  out->set_kind(std::string(drivers::toString(s.info.kind)));
  out->set_backend(s.info.backend);
  out->set_model(s.info.model);
  out->set_serial(s.info.serial);
  out->set_firmware(s.info.firmware);
  out->set_state(std::string(drivers::toString(s.state)));
  out->set_in_use(s.in_use);
  for (const auto& p : s.properties) toProto(p, out->add_properties());
}

void toProto(const FileEntry& f, pb::FileInfo* out, bool recovered = false) {
  out->set_path(f.path);
  out->set_sha256(f.sha256);
  out->set_bytes(f.bytes);
  out->set_role(f.role);
  out->set_corrupt(f.corrupt);
  out->set_recovered(recovered);
}

void toProto(const CatalogueEntry& e, pb::CaptureSummary* out) {
  out->set_id(e.id);
  out->set_state(e.state);
  out->set_kind(e.kind);
  out->set_mode(e.mode);
  out->set_subject_id(e.subject_id);
  out->set_session_id(e.session_id);
  out->set_notes(e.notes);
  out->set_started_at(e.started_at);
  out->set_finished_at(e.finished_at);
  out->set_error(e.error);
  out->set_references_from(e.references_from);
  out->set_files(e.files);
  out->set_bytes(e.bytes);
  out->set_steps_done(e.steps_done);
  out->set_steps_total(e.steps_total);
  out->set_processing_state(e.processing_state);
  out->set_processing_error(e.processing_error);
}

pb::CaptureEvent toProto(const DaemonEvent& e) {
  pb::CaptureEvent out;
  using T = DaemonEvent::Type;
  switch (e.type) {
    case T::Started:
      out.set_type(pb::CaptureEvent::STARTED);
      break;
    case T::StepStarted:
      out.set_type(pb::CaptureEvent::STEP_STARTED);
      break;
    case T::StepFinished:
      out.set_type(pb::CaptureEvent::STEP_FINISHED);
      break;
    case T::Retrying:
      out.set_type(pb::CaptureEvent::RETRYING);
      break;
    case T::CaptureFinished:
      out.set_type(pb::CaptureEvent::CAPTURE_FINISHED);
      break;
    case T::ProcessingStarted:
      out.set_type(pb::CaptureEvent::PROCESSING_STARTED);
      break;
    case T::ProcessingProgress:
      out.set_type(pb::CaptureEvent::PROCESSING_PROGRESS);
      break;
    case T::ProcessingFinished:
      out.set_type(pb::CaptureEvent::PROCESSING_FINISHED);
      break;
  }
  out.set_capture_id(e.capture_id);
  out.set_step(e.step);
  out.set_total_steps(e.total_steps);
  out.set_step_kind(e.step_kind);
  out.set_wavelength_nm(e.wavelength_nm);
  out.set_exposure_s(e.exposure_s);
  out.set_message(e.message);
  if (e.file) toProto(*e.file, out.mutable_file());
  out.set_state(e.state);
  out.set_error(e.error);
  out.set_fraction(e.fraction);
  out.set_time(e.time);
  out.set_stage(e.stage);
  return out;
}

// ---- capture event stream
// ----------------------------------------------------------------------------------

// Streams one capture's events; ends after CAPTURE_FINISHED (or PROCESSING_FINISHED when it includes
// processing) with the outcome's status code. Events arrive from the EventHub under its lock.
class EventStream final : public grpc::ServerWriteReactor<pb::CaptureEvent> {
 public:
  EventStream(EventHub& hub, bool include_processing) : hub_(hub), include_processing_(include_processing) {}

  EventHub::Callback callback() {
    return [this](const DaemonEvent& e) { onEvent(e); };
  }
  void setToken(uint64_t token) { token_ = token; }
  // Ends the stream without events (request rejected).
  void reject(const grpc::Status& status) {
    std::lock_guard lock(mutex_);
    finished_ = true;
    Finish(status);
  }
  // A capture that finished before anyone watched (no history in the hub): one synthetic final event.
  void finalOnly(const pb::CaptureEvent& e, const grpc::Status& status) {
    std::lock_guard lock(mutex_);
    queue_.push_back(e);
    closing_ = true;
    final_ = status;
    pump();
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard lock(mutex_);
    writing_ = false;
    if (!ok) {
      if (!finished_) {
        finished_ = true;
        Finish(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
      }
      return;
    }
    pump();
  }
  void OnCancel() override {
    std::lock_guard lock(mutex_);
    if (!finished_) {
      finished_ = true;
      Finish(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"));
    }
  }
  void OnDone() override {
    if (token_) hub_.unsubscribe(token_);  // waits for a callback in progress to return
    delete this;
  }

 private:
  void onEvent(const DaemonEvent& e) {
    std::lock_guard lock(mutex_);
    if (finished_ || closing_) return;
    queue_.push_back(toProto(e));
    const bool last =
        (e.type == DaemonEvent::Type::CaptureFinished && !(include_processing_ && e.processing_follows)) ||
        (e.type == DaemonEvent::Type::ProcessingFinished && include_processing_);
    if (last) {
      closing_ = true;
      final_ = e.code == absl::StatusCode::kOk
                   ? grpc::Status::OK
                   : grpc::Status(
                         static_cast<grpc::StatusCode>(e.code),
                         fmt::format("capture {}: {}", e.capture_id, e.error.empty() ? e.state : e.error));
    }
    pump();
  }
  void pump() {  // mutex_ held
    if (writing_ || finished_) return;
    if (!queue_.empty()) {
      current_ = std::move(queue_.front());
      queue_.pop_front();
      writing_ = true;
      StartWrite(&current_);
    } else if (closing_) {
      finished_ = true;
      Finish(final_);
    }
  }

  EventHub& hub_;
  bool include_processing_;
  uint64_t token_ = 0;
  std::mutex mutex_;
  std::deque<pb::CaptureEvent> queue_;
  pb::CaptureEvent current_;
  bool writing_ = false, closing_ = false, finished_ = false;
  grpc::Status final_;
};

CaptureRequest fromProto(const pb::StartCaptureRequest& r) {
  CaptureRequest c;
  c.kind = r.kind() == pb::CAPTURE_KIND_REFERENCE ? "reference" : "subject";
  c.wavelengths_nm.assign(r.wavelengths_nm().begin(), r.wavelengths_nm().end());
  c.exposures_s.assign(r.exposures_s().begin(), r.exposures_s().end());
  c.white_exposures_s.assign(r.white_exposures_s().begin(), r.white_exposures_s().end());
  if (r.mode() == pb::SPECTRAL_MODE_LCTF) c.mode = SpectralMode::Lctf;
  if (r.mode() == pb::SPECTRAL_MODE_OL490) c.mode = SpectralMode::Ol490;
  c.subject_id = r.subject_id();
  c.session_id = r.session_id();
  c.notes = r.notes();
  c.white = r.white();
  c.dark = r.dark();
  c.references_from = r.references_from();
  if (r.has_dslr_raw()) c.dslr_raw = r.dslr_raw();
  return c;
}

// ---- file download
// -----------------------------------------------------------------------------------------

class FileStream final : public grpc::ServerWriteReactor<pb::FileChunk> {
 public:
  FileStream(fs::path path, uint64_t offset, std::string sha256)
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
  void OnWriteDone(bool ok) override {
    if (!ok) {
      Finish(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
      return;
    }
    next(false);
  }
  void OnDone() override { delete this; }

 private:
  void next(bool first) {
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
  fs::path path_;
  std::string sha_;
  std::ifstream in_;
  uint64_t total_ = 0, offset_ = 0;
  pb::FileChunk chunk_;
};

// ---- preview
// -------------------------------------------------------------------------------------------------

class PreviewStream final : public grpc::ServerWriteReactor<pb::PreviewFrame> {
 public:
  PreviewStream(PreviewHub& hub, PreviewSourceKind source, const pb::PreviewRequest& req,
                const PreviewConfig& config)
      : hub_(hub),
        max_frames_(req.max_frames()),
        max_side_(req.max_side() > 0 ? std::min(req.max_side(), config.max_side) : config.max_side),
        png_(req.format() == "png"),
        quality_(config.jpeg_quality) {
    if (!req.format().empty() && req.format() != "png" && req.format() != "jpeg") {
      finished_ = true;
      Finish(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "preview format must be jpeg or png"));
      return;
    }
    const double fps = req.fps() > 0 ? req.fps() : config.max_fps;
    min_interval_ = std::chrono::duration<double>(1.0 / std::min(fps, config.max_fps));
    std::lock_guard lock(mutex_);
    auto token = hub_.subscribe(source, fps,
                                [this](std::shared_ptr<const PreviewImage> img) { onFrame(std::move(img)); });
    if (!token.ok()) {
      finished_ = true;
      Finish(toGrpc(token.status()));
      return;
    }
    token_ = *token;
  }
  void OnWriteDone(bool ok) override {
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
  void OnCancel() override {
    std::lock_guard lock(mutex_);
    end(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"));
  }
  void OnDone() override {
    if (token_) hub_.unsubscribe(token_);
    delete this;
  }

 private:
  void onFrame(std::shared_ptr<const PreviewImage> img) {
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
  void send(std::shared_ptr<const PreviewImage> img) {  // mutex_ held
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
    frame_.set_source(img->source == PreviewSourceKind::Dslr ? "dslr" : "ccd");
    frame_.set_index(img->index);
    frame_.set_time(img->time);
    frame_.set_wavelength_nm(img->wavelength_nm);
    frame_.set_capture_id(img->capture_id);
    last_ = std::chrono::steady_clock::now();
    ++sent_;
    writing_ = true;
    StartWrite(&frame_);
  }
  void end(const grpc::Status& st) {  // mutex_ held
    if (finished_) return;
    finished_ = true;
    Finish(st);
  }
  PreviewHub& hub_;
  int max_frames_;
  int max_side_;
  bool png_;
  int quality_;
  std::chrono::duration<double> min_interval_{0.2};
  uint64_t token_ = 0;
  std::mutex mutex_;
  bool writing_ = false, finished_ = false;
  int sent_ = 0;
  std::chrono::steady_clock::time_point last_{};
  std::shared_ptr<const PreviewImage> pending_;
  pb::PreviewFrame frame_;
};

// ---- status stream
// -----------------------------------------------------------------------------------------

class StatusStream;

// One thread builds the status at most every 100 ms and hands it to every WatchStatus stream whose interval
// has passed or that has not seen the change yet.
class StatusBroadcaster {
 public:
  explicit StatusBroadcaster(std::function<pb::DaemonStatus()> build) : build_(std::move(build)) {
    heartbeat_.store(std::chrono::steady_clock::now().time_since_epoch().count());
    thread_ = std::jthread([this](std::stop_token st) { loop(st); });
  }
  ~StatusBroadcaster() { stop(); }
  void stop() {
    thread_.request_stop();
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  void add(StatusStream* s);
  void remove(StatusStream* s);
  double heartbeatAgeS() const {
    const auto then =
        std::chrono::steady_clock::time_point(std::chrono::steady_clock::duration(heartbeat_.load()));
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - then).count();
  }

 private:
  void loop(std::stop_token st);
  std::function<pb::DaemonStatus()> build_;
  std::mutex mutex_;
  std::condition_variable_any cv_;
  std::set<StatusStream*> streams_;
  std::atomic<int64_t> heartbeat_{0};
  std::jthread thread_;
};

class StatusStream final : public grpc::ServerWriteReactor<pb::DaemonStatus> {
 public:
  StatusStream(StatusBroadcaster& b, double interval_s, pb::DaemonStatus first) : b_(b) {
    interval_ = std::chrono::duration<double>(interval_s <= 0 ? 1.0 : std::max(0.1, interval_s));
    {
      std::lock_guard lock(mutex_);
      send(std::move(first));
    }
    b_.add(this);  // outside our lock: the broadcaster locks itself, then us
  }
  // From the broadcaster thread.
  void offer(const pb::DaemonStatus& s, const std::string& fingerprint) {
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
  void OnWriteDone(bool ok) override {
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
  void OnCancel() override {
    std::lock_guard lock(mutex_);
    end(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"));
  }
  void OnDone() override {
    b_.remove(this);  // waits for an offer() in progress
    delete this;
  }
  void shutdown() {
    std::lock_guard lock(mutex_);
    end(grpc::Status(grpc::StatusCode::UNAVAILABLE, "the daemon is shutting down"));
  }

 private:
  void send(pb::DaemonStatus s) {  // mutex_ held
    current_ = std::move(s);
    last_sent_ = std::chrono::steady_clock::now();
    writing_ = true;
    StartWrite(&current_);
  }
  void end(const grpc::Status& st) {
    if (finished_) return;
    finished_ = true;
    Finish(st);
  }
  StatusBroadcaster& b_;
  std::chrono::duration<double> interval_;
  std::mutex mutex_;
  bool writing_ = false, finished_ = false;
  pb::DaemonStatus current_;
  std::optional<pb::DaemonStatus> pending_;
  std::string last_fingerprint_;
  std::chrono::steady_clock::time_point last_sent_{};
};

void StatusBroadcaster::add(StatusStream* s) {
  std::lock_guard lock(mutex_);
  streams_.insert(s);
}
void StatusBroadcaster::remove(StatusStream* s) {
  std::lock_guard lock(mutex_);
  streams_.erase(s);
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

}  // namespace

// ---- services
// ----------------------------------------------------------------------------------------------

class DaemonServer::Impl {
 public:
  Impl(DeviceManager& devices, CaptureStore& store, Catalogue& catalogue, CaptureController& controller,
       PreviewHub& preview, ServerInfo info, std::shared_ptr<spdlog::logger> logger)
      : devices_(devices),
        store_(store),
        catalogue_(catalogue),
        controller_(controller),
        preview_(preview),
        info_(std::move(info)),
        log_(std::move(logger)),
        started_(std::chrono::steady_clock::now()),
        devices_svc_(*this),
        captures_svc_(*this),
        daemon_svc_(*this),
        preview_svc_(*this),
        scenes_svc_(*this) {}

  pb::DaemonStatus buildStatus() {
    pb::DaemonStatus s;
    s.set_version(kVersion);
    s.set_git(gitRevision());
    s.set_uptime_s(std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
    s.set_rig_name(devices_.rig().name());
    s.set_simulated(devices_.rig().simulated());
    s.set_renderer(devices_.rig().rendererName());
    const StatusSnapshot st = controller_.status();
    s.set_state(st.state);
    s.set_capture_id(st.capture_id);
    s.set_step(st.step);
    s.set_total_steps(st.total_steps);
    s.set_step_message(st.step_message);
    s.set_processing_capture_id(st.processing_capture_id);
    s.set_processing_stage(st.processing_stage);
    s.set_processing_fraction(st.processing_fraction);
    s.set_processing_queued(st.processing_queued);
    s.set_data_root(store_.root().string());
    s.set_free_bytes(freeBytes());
    s.set_captures(st.captures);
    s.set_listen(listen_);
    s.set_config_file(info_.config_file);
    for (const std::string& role : devices_.rig().roles()) {
      auto* d = s.add_devices();
      d->set_role(role);
      d->set_state(std::string(drivers::toString(devices_.rig().device(role)->state())));
    }
    s.set_last_capture_id(st.last_capture_id);
    s.set_last_capture_state(st.last_capture_state);
    s.set_last_error(st.last_error);
    return s;
  }

  // statvfs at most once per second: status is polled by many clients.
  uint64_t freeBytes() {
    std::lock_guard lock(free_mutex_);
    const auto now = std::chrono::steady_clock::now();
    if (now - free_at_ > std::chrono::seconds(1)) {
      auto f = store_.freeBytes();
      free_bytes_ = f.ok() ? *f : 0;
      free_at_ = now;
    }
    return free_bytes_;
  }

  StatusOr<pb::Capture> captureInfo(const std::string& id) {
    if (!isValidCaptureId(id))
      return absl::InvalidArgumentError(
          fmt::format("'{}' is not a capture id (YYYYMMDDTHHMMSSZ-xxxxxx)", id));
    auto text = readFile(store_.captureDir(id) / "manifest.json");
    if (!text.ok()) {
      if (text.status().code() == absl::StatusCode::kNotFound)
        return absl::NotFoundError(fmt::format("no capture {} (mvhsictl list shows the captures)", id));
      return text.status();
    }
    auto m = capture::parseManifest(*text, capture::kManifestFile, absl::StatusCode::kDataLoss);
    if (!m.ok()) return m.status();
    pb::Capture c;
    CatalogueEntry e = CatalogueEntry::fromManifest(*m);
    if (auto row = catalogue_.get(id); row.ok() && row->has_value()) {
      e.processing_state = (*row)->processing_state;
      e.processing_error = (*row)->processing_error;
    }
    toProto(e, c.mutable_summary());
    for (const auto& f : m->files) toProto(f, c.add_files());
    for (const auto& f : m->recovered_files) toProto(f, c.add_files(), true);
    // Results of processing (processed/): checksummed here, they are not in the manifest.
    const fs::path processed = store_.captureDir(id) / "processed";
    std::error_code ec;
    if (fs::is_directory(processed, ec)) {
      std::vector<fs::path> files;
      for (auto it = fs::recursive_directory_iterator(processed, ec);
           !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
        if (it->is_regular_file()) files.push_back(it->path());
      std::sort(files.begin(), files.end());
      for (const auto& p : files) {
        FileEntry f;
        f.path = fs::relative(p, store_.captureDir(id)).string();
        f.bytes = fs::file_size(p, ec);
        f.sha256 = sha256File(p).value_or("");
        f.role = "processed";
        toProto(f, c.add_files());
      }
    }
    c.set_manifest_json(*text);
    c.set_directory(store_.captureDir(id).string());
    return c;
  }

  // -- Devices
  class DevicesSvc final : public pb::Devices::CallbackService {
   public:
    explicit DevicesSvc(Impl& s) : s_(s) {}
    ServerUnaryReactor* ListDevices(CallbackServerContext* ctx, const pb::ListDevicesRequest* req,
                                    pb::ListDevicesResponse* resp) override {
      for (const auto& d : s_.devices_.list(req->with_properties())) toProto(d, resp->add_devices());
      return finish(ctx, OkStatus());
    }
    ServerUnaryReactor* GetDevice(CallbackServerContext* ctx, const pb::GetDeviceRequest* req,
                                  pb::Device* resp) override {
      auto d = s_.devices_.get(req->role());
      if (d.ok()) toProto(*d, resp);
      return finish(ctx, d.status());
    }
    ServerUnaryReactor* SetProperty(CallbackServerContext* ctx, const pb::SetPropertyRequest* req,
                                    pb::SetPropertyResponse* resp) override {
      std::optional<drivers::PropertyValue> value;
      if (req->has_value()) value = fromProto(req->value());
      if (!value && req->text().empty())
        return finish(ctx, absl::InvalidArgumentError("SetProperty needs a value or a text"));
      auto p = s_.devices_.setProperty(req->role(), req->name(), value, req->text());
      if (p.ok()) {
        toProto(*p, resp->mutable_property());
        s_.log_->info("{}.{} set to {}", req->role(), req->name(),
                      p->value ? drivers::toString(*p->value) : "?");
      }
      return finish(ctx, p.status());
    }

   private:
    Impl& s_;
  };

  // -- Captures
  class CapturesSvc final : public pb::Captures::CallbackService {
   public:
    explicit CapturesSvc(Impl& s) : s_(s) {}
    grpc::ServerWriteReactor<pb::CaptureEvent>* StartCapture(CallbackServerContext*,
                                                             const pb::StartCaptureRequest* req) override {
      auto* stream = new EventStream(s_.controller_.events(), req->wait_for_processing());
      uint64_t token = 0;
      auto id = s_.controller_.start(fromProto(*req), req->skip_processing(), stream->callback(), &token);
      if (!id.ok()) {
        stream->reject(toGrpc(id.status()));
        return stream;
      }
      stream->setToken(token);
      return stream;
    }
    grpc::ServerWriteReactor<pb::CaptureEvent>* WatchCapture(CallbackServerContext*,
                                                             const pb::WatchCaptureRequest* req) override {
      auto* stream = new EventStream(s_.controller_.events(), req->include_processing());
      if (s_.controller_.events().hasHistory(req->id())) {
        stream->setToken(s_.controller_.events().subscribe(req->id(), stream->callback()));
        return stream;
      }
      // Finished before this daemon started (or long ago): its final state from the manifest.
      auto c = s_.captureInfo(req->id());
      if (!c.ok()) {
        stream->reject(toGrpc(c.status()));
        return stream;
      }
      pb::CaptureEvent e;
      e.set_type(pb::CaptureEvent::CAPTURE_FINISHED);
      e.set_capture_id(req->id());
      e.set_state(c->summary().state());
      e.set_error(c->summary().error());
      e.set_step(c->summary().steps_done());
      e.set_total_steps(c->summary().steps_total());
      e.set_message("capture " + c->summary().state());
      stream->finalOnly(e, grpc::Status::OK);
      return stream;
    }
    ServerUnaryReactor* AbortCapture(CallbackServerContext* ctx, const pb::AbortCaptureRequest* req,
                                     pb::AbortCaptureResponse* resp) override {
      auto id = s_.controller_.abort(req->id(), req->reason());
      if (id.ok()) {
        resp->set_capture_id(*id);
        s_.log_->info("capture {}: abort requested{}", *id,
                      req->reason().empty() ? "" : ": " + req->reason());
      }
      return finish(ctx, id.status());
    }
    ServerUnaryReactor* GetCapture(CallbackServerContext* ctx, const pb::GetCaptureRequest* req,
                                   pb::Capture* resp) override {
      auto c = s_.captureInfo(req->id());
      if (c.ok()) *resp = std::move(*c);
      return finish(ctx, c.status());
    }
    ServerUnaryReactor* ListCaptures(CallbackServerContext* ctx, const pb::ListCapturesRequest* req,
                                     pb::ListCapturesResponse* resp) override {
      CatalogueQuery q;
      q.subject_id = req->subject_id();
      q.state = req->state();
      q.kind = req->kind();
      q.limit = req->limit();
      auto rows = s_.catalogue_.list(q);
      if (rows.ok())
        for (const auto& r : *rows) toProto(r, resp->add_captures());
      return finish(ctx, rows.status());
    }
    ServerUnaryReactor* DeleteCapture(CallbackServerContext* ctx, const pb::DeleteCaptureRequest* req,
                                      pb::DeleteCaptureResponse*) override {
      if (!isValidCaptureId(req->id()))
        return finish(ctx, absl::InvalidArgumentError(fmt::format("'{}' is not a capture id", req->id())));
      return finish(ctx, s_.controller_.deleteCapture(req->id(), req->force()));
    }
    grpc::ServerWriteReactor<pb::FileChunk>* DownloadFile(CallbackServerContext*,
                                                          const pb::DownloadFileRequest* req) override {
      class Rejected final : public grpc::ServerWriteReactor<pb::FileChunk> {
       public:
        explicit Rejected(const grpc::Status& st) { Finish(st); }
        void OnDone() override { delete this; }
      };
      // Only files the capture lists: no path of the client's choosing reaches the file system.
      auto c = s_.captureInfo(req->capture_id());
      if (!c.ok()) return new Rejected(toGrpc(c.status()));
      for (const auto& f : c->files())
        if (f.path() == req->path())
          return new FileStream(s_.store_.captureDir(req->capture_id()) / f.path(), req->offset(),
                                f.sha256());
      return new Rejected(
          grpc::Status(grpc::StatusCode::NOT_FOUND,
                       fmt::format("capture {} has no file '{}' (mvhsictl show {} lists them)",
                                   req->capture_id(), req->path(), req->capture_id())));
    }
    grpc::ServerWriteReactor<pb::CaptureEvent>* ProcessCapture(
        CallbackServerContext*, const pb::ProcessCaptureRequest* req) override {
      auto* stream = new EventStream(s_.controller_.events(), true);
      if (!isValidCaptureId(req->id())) {
        stream->reject(
            grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "'" + req->id() + "' is not a capture id"));
        return stream;
      }
      uint64_t token = 0;
      Status st = s_.controller_.process(req->id(), stream->callback(), &token);
      if (!st.ok()) {
        stream->reject(toGrpc(st));
        return stream;
      }
      stream->setToken(token);
      return stream;
    }

   private:
    Impl& s_;
  };

  // -- Daemon
  class DaemonSvc final : public pb::Daemon::CallbackService {
   public:
    explicit DaemonSvc(Impl& s) : s_(s) {}
    ServerUnaryReactor* GetStatus(CallbackServerContext* ctx, const pb::GetStatusRequest*,
                                  pb::DaemonStatus* resp) override {
      *resp = s_.buildStatus();
      return finish(ctx, OkStatus());
    }
    grpc::ServerWriteReactor<pb::DaemonStatus>* WatchStatus(CallbackServerContext*,
                                                            const pb::WatchStatusRequest* req) override {
      return new StatusStream(*s_.broadcaster_, req->interval_s(), s_.buildStatus());
    }

   private:
    Impl& s_;
  };

  // -- Preview
  class PreviewSvc final : public pb::Preview::CallbackService {
   public:
    explicit PreviewSvc(Impl& s) : s_(s) {}
    grpc::ServerWriteReactor<pb::PreviewFrame>* StreamPreview(CallbackServerContext*,
                                                              const pb::PreviewRequest* req) override {
      const PreviewSourceKind src =
          req->source() == pb::PREVIEW_SOURCE_CCD ? PreviewSourceKind::Ccd : PreviewSourceKind::Dslr;
      return new PreviewStream(s_.preview_, src, *req, s_.info_.preview);
    }

   private:
    Impl& s_;
  };

  // -- Scenes
  class ScenesSvc final : public pb::Scenes::CallbackService {
   public:
    explicit ScenesSvc(Impl& s) : s_(s) {}
    ServerUnaryReactor* ListScenes(CallbackServerContext* ctx, const pb::ListScenesRequest*,
                                   pb::ListScenesResponse* resp) override {
      auto* world = s_.devices_.rig().world();
      if (!world) return finish(ctx, notSimulated());
      resp->set_renderer(world->renderer().name());
      for (const auto& sc : world->renderer().availableScenes()) resp->add_scenes(sc);
      resp->set_current(world->renderer().sceneName());
      resp->set_scene_time_s(world->sceneTimeS());
      return finish(ctx, OkStatus());
    }
    ServerUnaryReactor* LoadScene(CallbackServerContext* ctx, const pb::LoadSceneRequest* req,
                                  pb::LoadSceneResponse* resp) override {
      auto* world = s_.devices_.rig().world();
      if (!world) return finish(ctx, notSimulated());
      if (s_.controller_.running())
        return finish(ctx,
                      absl::FailedPreconditionError("a capture is running; load the scene between captures"));
      std::map<std::string, std::string> params(req->params().begin(), req->params().end());
      Status st = world->loadScene(req->scene(), params);
      if (st.ok()) {
        resp->set_scene(req->scene());
        s_.log_->info("scene '{}' loaded", req->scene());
      }
      return finish(ctx, st);
    }

   private:
    static Status notSimulated() {
      return absl::FailedPreconditionError("this rig is not simulated: scenes exist only on simulated rigs");
    }
    Impl& s_;
  };

  DeviceManager& devices_;
  CaptureStore& store_;
  Catalogue& catalogue_;
  CaptureController& controller_;
  PreviewHub& preview_;
  ServerInfo info_;
  std::shared_ptr<spdlog::logger> log_;
  std::chrono::steady_clock::time_point started_;
  std::string listen_;
  std::mutex free_mutex_;
  std::chrono::steady_clock::time_point free_at_{};
  uint64_t free_bytes_ = 0;
  DevicesSvc devices_svc_;
  CapturesSvc captures_svc_;
  DaemonSvc daemon_svc_;
  PreviewSvc preview_svc_;
  ScenesSvc scenes_svc_;
  std::unique_ptr<StatusBroadcaster> broadcaster_;
  std::unique_ptr<grpc::Server> server_;
};

DaemonServer::DaemonServer(DeviceManager& devices, CaptureStore& store, Catalogue& catalogue,
                           CaptureController& controller, PreviewHub& preview, ServerInfo info,
                           std::shared_ptr<spdlog::logger> logger)
    : impl_(std::make_unique<Impl>(devices, store, catalogue, controller, preview, std::move(info),
                                   std::move(logger))) {}

DaemonServer::~DaemonServer() { shutdown(std::chrono::milliseconds(500)); }

Status DaemonServer::start() {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(impl_->info_.listen, grpc::InsecureServerCredentials(), &port_);
  builder.RegisterService(&impl_->devices_svc_);
  builder.RegisterService(&impl_->captures_svc_);
  builder.RegisterService(&impl_->daemon_svc_);
  builder.RegisterService(&impl_->preview_svc_);
  builder.RegisterService(&impl_->scenes_svc_);
  builder.SetMaxSendMessageSize(8 << 20);
  impl_->server_ = builder.BuildAndStart();
  if (!impl_->server_ || port_ == 0)
    return absl::UnavailableError(fmt::format(
        "cannot listen on {} (address in use, or not a valid host:port?); choose another with --listen",
        impl_->info_.listen));
  const std::string host = impl_->info_.listen.substr(0, impl_->info_.listen.rfind(':'));
  impl_->listen_ = fmt::format("{}:{}", host, port_);
  impl_->broadcaster_ = std::make_unique<StatusBroadcaster>([this] { return impl_->buildStatus(); });
  auto* health = impl_->server_->GetHealthCheckService();
  health->SetServingStatus("", true);
  for (const char* svc :
       {"mvhsi.v1.Devices", "mvhsi.v1.Captures", "mvhsi.v1.Daemon", "mvhsi.v1.Preview", "mvhsi.v1.Scenes"})
    health->SetServingStatus(svc, true);
  return OkStatus();
}

void DaemonServer::shutdown(std::chrono::milliseconds grace) {
  if (!impl_ || !impl_->server_) return;
  impl_->server_->GetHealthCheckService()->SetServingStatus(false);
  if (impl_->broadcaster_) impl_->broadcaster_->stop();  // ends WatchStatus streams
  impl_->server_->Shutdown(std::chrono::system_clock::now() + grace);
  impl_->server_->Wait();
  impl_->server_.reset();
  impl_->broadcaster_.reset();
}

double DaemonServer::heartbeatAgeS() const {
  return impl_ && impl_->broadcaster_ ? impl_->broadcaster_->heartbeatAgeS() : 0.0;
}

}  // namespace mvhsi::daemon
