// SPDX-License-Identifier: Apache-2.0
// Aravis' GError codes → the project's Status codes (docs/conventions.md): a camera that stops answering is
// Unavailable, an unknown GenICam feature NotFound, a value the camera refuses OutOfRange.
#pragma once

#include <string_view>

#include "core/base/status.h"
#include "drivers/frame_camera/aravis_glib.h"

namespace mvhsi::drivers::aravis {

// The code for an Aravis error (ARV_DEVICE_ERROR, ARV_GC_ERROR, GIO errors).
absl::StatusCode statusCodeOf(const GError* error);

// OK when `error` holds nothing; otherwise "<context>: <Aravis' message>" with statusCodeOf().
Status statusFrom(const GErrorSlot& error, std::string_view context);

// True for errors that mean the camera is gone (no answer, transfer failure, not connected).
bool meansDisconnected(const GError* error);

}  // namespace mvhsi::drivers::aravis
