// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/conversions.h"

#include <cmath>
#include <utility>

#include "daemon/controller/request_checks.h"

namespace mvhsi::daemon {

grpc::Status toGrpc(const Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return toGrpc(status.code(), messageOf(status));
}

grpc::Status toGrpc(absl::StatusCode code, std::string message) {
  if (code == absl::StatusCode::kOk) return grpc::Status::OK;
  if (message.size() > kMaxErrorBytes) {
    size_t cut = kMaxErrorBytes;
    while (cut > 0 && (static_cast<unsigned char>(message[cut]) & 0xC0) == 0x80) --cut;  // a UTF-8 boundary
    message.resize(cut);
    message += "…";
  }
  return grpc::Status(static_cast<grpc::StatusCode>(code), message);
}

namespace {

template <typename E, size_t N>
E lookup(std::string_view text, const std::pair<std::string_view, E> (&table)[N]) {
  for (const auto& [name, value] : table)
    if (name == text) return value;
  return E(0);  // every mvhsi.v1 enum's UNSPECIFIED
}

}  // namespace

pb::CaptureState toProto(CaptureState state) {
  switch (state) {
    case CaptureState::InProgress:
      return pb::CAPTURE_STATE_IN_PROGRESS;
    case CaptureState::Complete:
      return pb::CAPTURE_STATE_COMPLETE;
    case CaptureState::Incomplete:
      return pb::CAPTURE_STATE_INCOMPLETE;
    case CaptureState::Aborted:
      return pb::CAPTURE_STATE_ABORTED;
    case CaptureState::Failed:
      return pb::CAPTURE_STATE_FAILED;
  }
  return pb::CAPTURE_STATE_UNSPECIFIED;
}

pb::CaptureKind toProto(CaptureKind kind) {
  return kind == CaptureKind::Reference ? pb::CAPTURE_KIND_REFERENCE : pb::CAPTURE_KIND_SUBJECT;
}

pb::SpectralMode toProto(SpectralMode mode) {
  return mode == SpectralMode::Ol490 ? pb::SPECTRAL_MODE_OL490 : pb::SPECTRAL_MODE_LCTF;
}

pb::ProcessingState toProto(ProcessingState state) {
  switch (state) {
    case ProcessingState::None:
      return pb::PROCESSING_STATE_UNSPECIFIED;
    case ProcessingState::Queued:
      return pb::PROCESSING_STATE_QUEUED;
    case ProcessingState::Running:
      return pb::PROCESSING_STATE_RUNNING;
    case ProcessingState::Complete:
      return pb::PROCESSING_STATE_COMPLETE;
    case ProcessingState::Failed:
      return pb::PROCESSING_STATE_FAILED;
    case ProcessingState::Interrupted:
      return pb::PROCESSING_STATE_INTERRUPTED;
    case ProcessingState::Skipped:
      return pb::PROCESSING_STATE_SKIPPED;
    case ProcessingState::Cancelled:
      return pb::PROCESSING_STATE_CANCELLED;
  }
  return pb::PROCESSING_STATE_UNSPECIFIED;
}

pb::CaptureState captureStateToProto(std::string_view state) {
  auto s = capture::parseCaptureState(state);
  return s.ok() ? toProto(*s) : pb::CAPTURE_STATE_UNSPECIFIED;
}

pb::ProcessingState processingStateToProto(std::string_view state) {
  auto s = capture::parseProcessingState(state);
  return s.ok() ? toProto(*s) : pb::PROCESSING_STATE_UNSPECIFIED;
}

pb::StepKind stepKindToProto(std::string_view kind) {
  static constexpr std::pair<std::string_view, pb::StepKind> kTable[] = {{"dslr", pb::STEP_KIND_DSLR},
                                                                         {"band", pb::STEP_KIND_BAND},
                                                                         {"white", pb::STEP_KIND_WHITE},
                                                                         {"dark", pb::STEP_KIND_DARK}};
  return lookup(kind, kTable);
}

pb::DaemonState daemonStateToProto(std::string_view state) {
  static constexpr std::pair<std::string_view, pb::DaemonState> kTable[] = {
      {"idle", pb::DAEMON_STATE_IDLE},
      {"capturing", pb::DAEMON_STATE_CAPTURING},
      {"stopping", pb::DAEMON_STATE_STOPPING}};
  return lookup(state, kTable);
}

pb::DeviceKind toProto(drivers::DeviceKind kind) {
  switch (kind) {
    case drivers::DeviceKind::StillCamera:
      return pb::DEVICE_KIND_STILL_CAMERA;
    case drivers::DeviceKind::FrameCamera:
      return pb::DEVICE_KIND_FRAME_CAMERA;
    case drivers::DeviceKind::TunableFilter:
      return pb::DEVICE_KIND_TUNABLE_FILTER;
    case drivers::DeviceKind::LightSource:
      return pb::DEVICE_KIND_LIGHT_SOURCE;
    case drivers::DeviceKind::Trigger:
      return pb::DEVICE_KIND_TRIGGER;
  }
  return pb::DEVICE_KIND_UNSPECIFIED;
}

pb::DeviceState toProto(drivers::DeviceState state) {
  switch (state) {
    case drivers::DeviceState::Closed:
      return pb::DEVICE_STATE_CLOSED;
    case drivers::DeviceState::Ready:
      return pb::DEVICE_STATE_READY;
    case drivers::DeviceState::Busy:
      return pb::DEVICE_STATE_BUSY;
    case drivers::DeviceState::Error:
      return pb::DEVICE_STATE_ERROR;
    case drivers::DeviceState::Disconnected:
      return pb::DEVICE_STATE_DISCONNECTED;
  }
  return pb::DEVICE_STATE_UNSPECIFIED;
}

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
  out->set_role(std::string(drivers::toString(s.role)));
  out->set_kind(std::string(drivers::toString(s.info.kind)));
  out->set_kind_enum(toProto(s.info.kind));
  out->set_backend(s.info.backend);
  out->set_model(s.info.model);
  out->set_serial(s.info.serial);
  out->set_firmware(s.info.firmware);
  out->set_state(std::string(drivers::toString(s.state)));
  out->set_state_enum(toProto(s.state));
  out->set_in_use(s.in_use);
  for (const auto& p : s.properties) toProto(p, out->add_properties());
  out->set_connection(toProto(s.connection.connection));
  out->set_reconnect_attempts(s.connection.attempts);
  out->set_last_error(s.connection.last_error);
  out->set_next_attempt_in_s(s.next_attempt_in_s);
  for (const auto& [name, value] : s.transport) (*out->mutable_transport())[name] = value;
}

pb::ConnectionState toProto(Connection connection) {
  switch (connection) {
    case Connection::Connecting:
      return pb::CONNECTION_STATE_CONNECTING;
    case Connection::Connected:
      return pb::CONNECTION_STATE_CONNECTED;
    case Connection::Lost:
      return pb::CONNECTION_STATE_LOST;
    case Connection::Closed:
      return pb::CONNECTION_STATE_CLOSED;
  }
  return pb::CONNECTION_STATE_UNSPECIFIED;
}

pb::DeviceEvent toDeviceEvent(const DaemonEvent& e) {
  pb::DeviceEvent out;
  if (e.device) out.set_role(std::string(drivers::toString(*e.device)));
  out.set_state(toProto(e.device_state));
  out.set_connection(toProto(e.connection));
  out.set_message(e.message);
  out.set_time(e.time);
  return out;
}

void toProto(const FileEntry& f, pb::FileInfo* out, bool recovered) {
  out->set_path(f.path);
  out->set_sha256(f.sha256);
  out->set_bytes(f.bytes);
  out->set_role(f.role);
  out->set_corrupt(f.corrupt);
  out->set_recovered(recovered);
}

void toProto(const CatalogueEntry& e, pb::CaptureSummary* out) {
  out->set_id(e.id);
  out->set_state(std::string(toString(e.state)));
  out->set_state_enum(toProto(e.state));
  out->set_kind(std::string(toString(e.kind)));
  out->set_kind_enum(toProto(e.kind));
  out->set_mode(std::string(toString(e.mode)));
  out->set_mode_enum(toProto(e.mode));
  out->set_subject_id(e.subject_id);
  out->set_session_id(e.session_id);
  out->set_notes(e.notes);
  out->set_started_at(e.started_at);
  out->set_finished_at(e.finished_at);
  out->set_error(e.error);
  out->set_references_from(e.references_from);
  out->set_run_id(e.run_id);
  out->set_run_stage(e.run_stage);
  out->set_files(e.files);
  out->set_bytes(e.bytes);
  out->set_steps_done(e.steps_done);
  out->set_steps_total(e.steps_total);
  out->set_processing_state(std::string(toString(e.processing_state)));
  out->set_processing_state_enum(toProto(e.processing_state));
  out->set_processing_error(e.processing_error);
}

void toProto(const CaptureDetails& c, pb::Capture* out) {
  toProto(c.summary, out->mutable_summary());
  for (const auto& f : c.files) toProto(f, out->add_files());
  for (const auto& f : c.recovered_files) toProto(f, out->add_files(), true);
  for (const auto& f : c.processed_files) toProto(f, out->add_files());
  out->set_manifest_json(c.manifest_json);
  out->set_directory(c.directory.string());
}

namespace {

pb::CaptureEvent::Type toProto(DaemonEvent::Type type) {
  using T = DaemonEvent::Type;
  switch (type) {
    case T::Started:
      return pb::CaptureEvent::STARTED;
    case T::StepStarted:
      return pb::CaptureEvent::STEP_STARTED;
    case T::StepFinished:
      return pb::CaptureEvent::STEP_FINISHED;
    case T::Retrying:
      return pb::CaptureEvent::RETRYING;
    case T::CaptureFinished:
      return pb::CaptureEvent::CAPTURE_FINISHED;
    case T::ProcessingStarted:
      return pb::CaptureEvent::PROCESSING_STARTED;
    case T::ProcessingProgress:
      return pb::CaptureEvent::PROCESSING_PROGRESS;
    case T::ProcessingFinished:
      return pb::CaptureEvent::PROCESSING_FINISHED;
    case T::DeviceChanged:
      return pb::CaptureEvent::DEVICE_CHANGED;
    case T::OperatorPrompt:
      return pb::CaptureEvent::OPERATOR_PROMPT;
  }
  return pb::CaptureEvent::TYPE_UNSPECIFIED;
}

}  // namespace

pb::CaptureEvent toProto(const DaemonEvent& e) {
  pb::CaptureEvent out;
  out.set_type(toProto(e.type));
  out.set_capture_id(e.capture_id);
  out.set_step(e.step);
  out.set_total_steps(e.total_steps);
  out.set_step_kind(e.step_kind);
  out.set_step_kind_enum(stepKindToProto(e.step_kind));
  out.set_wavelength_nm(e.wavelength_nm);
  out.set_exposure_s(e.exposure_s);
  out.set_message(e.message);
  if (e.file) toProto(*e.file, out.mutable_file());
  out.set_state(e.state);
  if (e.type == DaemonEvent::Type::CaptureFinished) out.set_capture_state_enum(captureStateToProto(e.state));
  if (e.type == DaemonEvent::Type::ProcessingFinished)
    out.set_processing_state_enum(processingStateToProto(e.state));
  out.set_error(e.error);
  out.set_fraction(e.fraction);
  out.set_time(e.time);
  out.set_stage(e.stage);
  if (e.type == DaemonEvent::Type::DeviceChanged) *out.mutable_device() = toDeviceEvent(e);
  out.set_prompt_id(e.prompt_id);
  if (e.prompt_action) out.set_prompt_action(toString(*e.prompt_action));
  return out;
}

pb::DaemonStatus toProto(const DaemonStatusReport& r) {
  pb::DaemonStatus s;
  const StatusSnapshot& c = r.controller;
  s.set_version(r.version);
  s.set_git(r.git);
  s.set_uptime_s(r.uptime_s);
  s.set_rig_name(r.rig_name);
  s.set_simulated(r.simulated);
  s.set_renderer(r.renderer);
  s.set_state(c.state);
  s.set_state_enum(daemonStateToProto(c.state));
  s.set_capture_id(c.capture_id);
  s.set_step(c.step);
  s.set_total_steps(c.total_steps);
  s.set_step_message(c.step_message);
  s.set_processing_capture_id(c.processing_capture_id);
  s.set_processing_stage(c.processing_stage);
  s.set_processing_fraction(c.processing_fraction);
  s.set_processing_queued(c.processing_queued);
  s.set_data_root(r.data_root);
  s.set_free_bytes(r.free_bytes);
  s.set_captures(c.captures);
  s.set_listen(r.listen);
  s.set_config_file(r.config_file);
  for (const DeviceStateEntry& d : r.devices) {
    auto* out = s.add_devices();
    out->set_role(std::string(drivers::toString(d.role)));
    out->set_state(std::string(drivers::toString(d.state)));
    out->set_state_enum(toProto(d.state));
  }
  s.set_last_capture_id(c.last_capture_id);
  s.set_last_capture_state(c.last_capture_state);
  s.set_last_capture_state_enum(captureStateToProto(c.last_capture_state));
  s.set_run_id(c.run_id);
  s.set_last_error(c.last_error);
  return s;
}

void toProto(const PreviewImage& img, pb::PreviewFrame* out) {
  const bool dslr = img.source == PreviewSourceKind::Dslr;
  out->set_source(dslr ? "dslr" : "ccd");
  out->set_source_enum(dslr ? pb::PREVIEW_SOURCE_DSLR : pb::PREVIEW_SOURCE_CCD);
  out->set_index(img.index);
  out->set_time(img.time);
  out->set_wavelength_nm(img.wavelength_nm);
  out->set_capture_id(img.capture_id);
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

namespace {

Status unknownEnum(std::string_view field, int value, std::string_view valid) {
  return absl::InvalidArgumentError(
      fmt::format("{}: {} is not a value this daemon knows ({})", field, value, valid));
}

}  // namespace

StatusOr<CaptureRequest> fromProto(const pb::StartCaptureRequest& r) {
  CaptureRequest c;
  switch (r.kind()) {
    case pb::CAPTURE_KIND_UNSPECIFIED:
    case pb::CAPTURE_KIND_SUBJECT:
      c.kind = CaptureKind::Subject;
      break;
    case pb::CAPTURE_KIND_REFERENCE:
      c.kind = CaptureKind::Reference;
      break;
    default:
      return unknownEnum("kind", r.kind(), "CAPTURE_KIND_SUBJECT or CAPTURE_KIND_REFERENCE");
  }
  switch (r.mode()) {
    case pb::SPECTRAL_MODE_UNSPECIFIED:
      break;  // the daemon's sequencer.mode
    case pb::SPECTRAL_MODE_LCTF:
      c.mode = SpectralMode::Lctf;
      break;
    case pb::SPECTRAL_MODE_OL490:
      c.mode = SpectralMode::Ol490;
      break;
    default:
      return unknownEnum("mode", r.mode(),
                         "SPECTRAL_MODE_LCTF, SPECTRAL_MODE_OL490, or unset for the daemon's default");
  }
  c.wavelengths_nm.assign(r.wavelengths_nm().begin(), r.wavelengths_nm().end());
  c.exposures_s.assign(r.exposures_s().begin(), r.exposures_s().end());
  c.white_exposures_s.assign(r.white_exposures_s().begin(), r.white_exposures_s().end());
  c.subject_id = r.subject_id();
  c.session_id = r.session_id();
  c.notes = r.notes();
  c.white = r.white();
  c.dark = r.dark();
  c.references_from = r.references_from();
  if (r.has_dslr_raw()) c.dslr_raw = r.dslr_raw();
  return c;
}

StatusOr<CatalogueQuery> fromProto(const pb::ListCapturesRequest& r) {
  MVHSI_RETURN_IF_ERROR(checkText("subject_id", r.subject_id(), kIdLimit));
  MVHSI_RETURN_IF_ERROR(checkText("session_id", r.session_id(), kIdLimit));
  MVHSI_RETURN_IF_ERROR(checkText("run_id", r.run_id(), kIdLimit));
  if (!r.state().empty() && !capture::parseCaptureState(r.state()).ok())
    return absl::InvalidArgumentError(
        fmt::format("state: {} is not a capture state (in_progress, complete, incomplete, aborted, failed)",
                    quoteForError(r.state())));
  if (!r.kind().empty() && !capture::parseCaptureKind(r.kind()).ok())
    return absl::InvalidArgumentError(
        fmt::format("kind: {} is not a capture kind (subject, reference)", quoteForError(r.kind())));
  if (r.limit() < 0)
    return absl::InvalidArgumentError(
        fmt::format("limit: {} is negative (0 lists every capture)", r.limit()));
  CatalogueQuery q;
  q.subject_id = r.subject_id();
  q.state = r.state();
  q.kind = r.kind();
  q.session_id = r.session_id();
  q.run_id = r.run_id();
  q.limit = r.limit();
  return q;
}

StatusOr<PreviewOptions> fromProto(const pb::PreviewRequest& r, const PreviewConfig& config) {
  PreviewOptions o;
  switch (r.source()) {
    case pb::PREVIEW_SOURCE_UNSPECIFIED:
    case pb::PREVIEW_SOURCE_DSLR:
      o.source = PreviewSourceKind::Dslr;
      break;
    case pb::PREVIEW_SOURCE_CCD:
      o.source = PreviewSourceKind::Ccd;
      break;
    default:
      return unknownEnum("source", r.source(), "PREVIEW_SOURCE_DSLR or PREVIEW_SOURCE_CCD");
  }
  if (!std::isfinite(r.fps()) || r.fps() < 0)
    return absl::InvalidArgumentError(fmt::format(
        "fps: {} is not a frame rate (> 0, or 0 for preview.max_fps = {})", r.fps(), config.max_fps));
  if (r.max_side() < 0)
    return absl::InvalidArgumentError(fmt::format(
        "max_side: {} is negative (> 0, or 0 for preview.max_side = {})", r.max_side(), config.max_side));
  if (r.max_frames() < 0)
    return absl::InvalidArgumentError(
        fmt::format("max_frames: {} is negative (0 streams until cancelled)", r.max_frames()));
  if (!r.format().empty() && r.format() != "png" && r.format() != "jpeg")
    return absl::InvalidArgumentError("preview format must be jpeg or png");
  o.fps = r.fps() > 0 ? std::min(r.fps(), config.max_fps) : config.max_fps;
  o.max_side = r.max_side() > 0 ? std::min(r.max_side(), config.max_side) : config.max_side;
  o.png = r.format() == "png";
  o.max_frames = r.max_frames();
  return o;
}

}  // namespace mvhsi::daemon
