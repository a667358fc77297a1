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

// absl and gRPC share the canonical codes: one to one.
grpc::Status toGrpc(const Status& status);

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

// Enum twins of the string fields; UNSPECIFIED for "" (and for a string the daemon does not write).
pb::CaptureState captureStateToProto(std::string_view state);
pb::CaptureKind captureKindToProto(std::string_view kind);
pb::SpectralMode spectralModeToProto(std::string_view mode);
pb::ProcessingState processingStateToProto(std::string_view state);
pb::StepKind stepKindToProto(std::string_view kind);
pb::DaemonState daemonStateToProto(std::string_view state);
pb::DeviceKind toProto(drivers::DeviceKind kind);
pb::DeviceState toProto(drivers::DeviceState state);

// Requests.
std::optional<drivers::PropertyValue> fromProto(const pb::PropertyValue& v);
CaptureRequest fromProto(const pb::StartCaptureRequest& r);
PreviewSourceKind fromProto(pb::PreviewSource source);

}  // namespace mvhsi::daemon
