// SPDX-License-Identifier: Apache-2.0
// Protocol runs to and from mvhsi.v1 messages (protocols.proto).
#pragma once

#include "daemon/protocol/protocol_runner.h"
#include "mvhsi/v1/protocols.pb.h"

namespace mvhsi::daemon {

namespace pb = ::mvhsi::v1;

pb::RunState toProto(protocol::RunState state);
void toProto(const protocol::Protocol& p, pb::ProtocolInfo* out, bool with_content);
// A run from its documents, then (when it is the active run) its live status on top.
void toProto(const protocol::RunSummary& s, pb::RunInfo* out);
void toProto(const protocol::RunStatus& s, pb::RunInfo* out);
pb::RunDocument toProto(const protocol::Document& d);

}  // namespace mvhsi::daemon
