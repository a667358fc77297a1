// SPDX-License-Identifier: Apache-2.0
// The gphoto2 transport seam: one camera session as libgphoto2 2.5 offers it (config widgets by name,
// capture or trigger-capture, events, the camera's file system), and the library that detects and opens
// cameras. Gphoto2Library (gphoto2_camera_lib.h) wraps libgphoto2 with RAII handles; FakeGphoto2
// (gphoto2_camera_fake.h) is the in-process camera the backend's protocol and state logic is tested on.
// Messages name the camera or file; the backend puts its device id in front.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::drivers {

struct GpFilePath {
  std::string folder{};  // "/store_00010001/DCIM/100CANON", "/" for the pentax camlib's virtual files
  std::string name{};    // "IMG_0001.CR2", "capt0000.pef"
  bool operator==(const GpFilePath&) const = default;
};

enum class GpWidgetType { Window, Section, Text, Range, Toggle, Radio, Menu, Button, Date };

struct GpWidget {
  std::string name{};  // "iso", "shutterspeed", "aperture", "f-number", "imageformat", …
  std::string label{};
  GpWidgetType type = GpWidgetType::Text;
  bool read_only = false;
  std::string value{};                 // Text/Radio/Menu as is; Range and Toggle as a number
  std::vector<std::string> choices{};  // Radio/Menu
  float min = 0, max = 0, step = 0;    // Range
};

enum class GpEventType { Timeout, FileAdded, FolderAdded, FileChanged, CaptureComplete, Unknown };

struct GpEvent {
  GpEventType type = GpEventType::Timeout;
  GpFilePath path{};  // FileAdded, FolderAdded, FileChanged
};

// What the camera's driver says it can do (CameraAbilities).
struct GpAbilities {
  std::string model{};
  std::string driver{};  // the camlib, e.g. "PTP/IP", "pentax"
  bool capture_image = false;
  bool trigger_capture = false;
  bool capture_preview = false;
  bool config = false;
  bool delete_files = false;
};

struct GpDetected {
  std::string model{};  // "Canon EOS 5D Mark II"
  std::string port{};   // "usb:001,005"
};

// One opened camera (gp_camera_init … gp_camera_exit).
class Gphoto2Camera {
 public:
  virtual ~Gphoto2Camera() = default;
  virtual const GpAbilities& abilities() const = 0;
  virtual std::string port() const = 0;
  // Model, serial, firmware as the camera's summary reports them (empty where it does not).
  virtual StatusOr<std::string> summary() = 0;

  // The widget called `name` (NotFound listing the names the camera has) and every settable leaf widget.
  virtual StatusOr<GpWidget> widget(std::string_view name) = 0;
  virtual StatusOr<std::vector<std::string>> widgetNames() = 0;
  // Writes one widget (Radio/Menu/Text: the text; Range: a number; Toggle: 0/1).
  virtual Status setWidget(std::string_view name, std::string_view value) = 0;

  // gp_camera_capture: fires the shutter and returns the (first) file; Unimplemented if unsupported.
  virtual StatusOr<GpFilePath> capture() = 0;
  // gp_camera_trigger_capture: fires without waiting; the files arrive as FileAdded events.
  virtual Status triggerCapture() = 0;
  virtual StatusOr<GpEvent> waitForEvent(std::chrono::milliseconds timeout) = 0;
  // A live-view frame (JPEG bytes), Unimplemented for cameras without preview.
  virtual StatusOr<std::vector<uint8_t>> capturePreview() = 0;

  // The folder's files as they are now (not a cached listing).
  virtual StatusOr<std::vector<std::string>> listFiles(std::string_view folder) = 0;
  virtual StatusOr<std::vector<std::string>> listFolders(std::string_view folder) = 0;
  virtual StatusOr<std::vector<uint8_t>> download(const GpFilePath& file) = 0;
  virtual Status deleteFile(const GpFilePath& file) = 0;
};

struct GpConnection {
  std::string model{};  // as libgphoto2's abilities list names it ("Canon EOS 5D Mark II", "Pentax K20D",
                        // "Directory Browse"); empty: the one camera autodetect finds
  std::string port{};   // "usb:", "usb:001,005", "usbscsi:/dev/sg1", "disk:/path"; empty: autodetect's
};

class Gphoto2Library {
 public:
  virtual ~Gphoto2Library() = default;
  // Cameras on the ports libgphoto2 can probe (USB, and usbscsi for mass-storage camlibs).
  virtual StatusOr<std::vector<GpDetected>> autodetect() = 0;
  // NotFound for an unknown model or port (naming near matches); Unavailable when no camera is found or it
  // does not answer.
  virtual StatusOr<std::unique_ptr<Gphoto2Camera>> open(const GpConnection& connection) = 0;
};

}  // namespace mvhsi::drivers

namespace mvhsi::drivers {

// The camera to open for `want` given what autodetect found: both set → `want`; otherwise the one detected
// camera matching the part that is set. Unavailable when none matches (the message says a camera autodetect
// does not know, like the Pentax K-x, needs both), FailedPrecondition when several do.
StatusOr<GpConnection> resolveConnection(const GpConnection& want, const std::vector<GpDetected>& detected);

}  // namespace mvhsi::drivers
