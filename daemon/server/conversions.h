// SPDX-License-Identifier: Apache-2.0
// The daemon's types to and from mvhsi.v1 messages: the one place where the domain meets the wire. Responses
// fill both the v1 string fields and their enum twins (docs/api.md, "Enums and the deprecated strings").
#pragma once

#include <grpcpp/grpcpp.h>

#include <optional>

#include "daemon/controller/capture_query.h"
#include "daemon/controller/daemon_status.h"
#include "daemon/controller/event_hub.h"
#include "daemon/devices/device_manager.h"
#include "daemon/preview/preview_hub.h"
#include "daemon/sequencer/sequencer.h"
#include "mvhsi/v1/captures.pb.h"
#include "mvhsi/v1/daemon.pb.h"
#include "mvhsi/v1/devices.pb.h"
#include "mvhsi/v1/preview.pb.h"

namespace mvhsi::daemon {

namespace pb = ::mvhsi::v1;

// absl and gRPC share the canonical codes: one to one. Messages longer than kMaxErrorBytes are cut, so an
// error that quotes a request cannot overflow the trailer it travels in.
inline constexpr size_t kMaxErrorBytes = 1024;
grpc::Status toGrpc(const Status& status);
grpc::Status toGrpc(absl::StatusCode code, std::string message);

// Responses.
void toProto(const drivers::PropertyValue& v, pb::PropertyValue* out);
void toProto(const PropertySnapshot& p, pb::Property* out);
void toProto(const DeviceSnapshot& s, pb::Device* out);
void toProto(const FileEntry& f, pb::FileInfo* out, bool recovered = false);
void toProto(const CatalogueEntry& e, pb::CaptureSummary* out);
void toProto(const CaptureDetails& c, pb::Capture* out);
pb::CaptureEvent toProto(const DaemonEvent& e);
pb::DaemonStatus toProto(const DaemonStatusReport& s);
void toProto(const PreviewImage& img, pb::PreviewFrame* out);

// The capture domain's enums; their string twins are capture::toString.
pb::CaptureState toProto(CaptureState state);
pb::CaptureKind toProto(CaptureKind kind);
pb::SpectralMode toProto(SpectralMode mode);
pb::ProcessingState toProto(ProcessingState state);

// Enum twins of the string fields of events and status; UNSPECIFIED for "" (and for a string the daemon does
// not write).
pb::CaptureState captureStateToProto(std::string_view state);
pb::ProcessingState processingStateToProto(std::string_view state);
pb::StepKind stepKindToProto(std::string_view kind);
pb::DaemonState daemonStateToProto(std::string_view state);
pb::DeviceKind toProto(drivers::DeviceKind kind);
pb::DeviceState toProto(drivers::DeviceState state);

// Requests: InvalidArgument naming the field for an enum number this daemon does not know (a newer
// client's, or garbage) and for values outside what the field means; never a silent default.
std::optional<drivers::PropertyValue> fromProto(const pb::PropertyValue& v);
StatusOr<CaptureRequest> fromProto(const pb::StartCaptureRequest& r);
StatusOr<CatalogueQuery> fromProto(const pb::ListCapturesRequest& r);

struct PreviewOptions {
  PreviewSourceKind source = PreviewSourceKind::Dslr;
  double fps = 0;      // > 0, at most preview.max_fps
  int max_side = 0;    // > 0, at most preview.max_side
  bool png = false;    // else JPEG
  int max_frames = 0;  // 0 = until cancelled
};
StatusOr<PreviewOptions> fromProto(const pb::PreviewRequest& r, const PreviewConfig& config);

}  // namespace mvhsi::daemon
