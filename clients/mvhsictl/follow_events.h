// SPDX-License-Identifier: Apache-2.0
// Follows a stream of capture events (StartCapture, WatchCapture, ProcessCapture): a progress bar or JSON
// lines, the capture id on stdout, and the exit code of how the stream ended.
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>

#include "session.h"

namespace mvhsi::ctl {

// With `abort_on_ctrl_c`, Ctrl-C asks the daemon to abort the capture (the stream then ends with it).
int followEvents(const Session& s, Client& client, grpc::ClientReaderInterface<v1::CaptureEvent>& reader,
                 bool abort_on_ctrl_c);

}  // namespace mvhsi::ctl
