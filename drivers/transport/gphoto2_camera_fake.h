// SPDX-License-Identifier: Apache-2.0
// An in-process libgphoto2 for tests: cameras with config widgets (radio choices, text, read-only), a card
// that captures write files to (JPEG and raw bytes the test supplies, named as the camera's camlib names
// them), capture returning the first file and the rest arriving as FileAdded events (as ptp2 and pentax do
// for RAW+JPEG), trigger-capture, and faults: the camera vanishing (every call Unavailable, like a pulled
// cable), busy replies, a corrupt download, capture unsupported (by abilities). Cameras that autodetect
// does not find (the Pentax K-x) open only with model and port given.
#pragma once

#include <deque>
#include <functional>
#include <map>
#include <mutex>

#include "drivers/transport/gphoto2_camera.h"

namespace mvhsi::drivers {

struct FakeCameraSpec {
  GpAbilities abilities{};
  std::string port = "usb:001,004";
  bool autodetected = true;
  std::string summary = "Model: Fake\nSerial Number: FAKE0001\n";
  std::vector<GpWidget> widgets{};
  std::string folder = "/store_00010001/DCIM/100FAKE";
  std::string name_pattern = "IMG_{:04d}";  // fmt pattern of the shot number, without extension
  std::string format_widget = "imageformat";
  // Extensions each value of format_widget writes, in the order the camera reports them (first: capture()'s
  // path, the rest: FileAdded events).
  std::map<std::string, std::vector<std::string>> files_per_format{};
  std::vector<uint8_t> jpeg{};  // bytes of every .jpg written
  std::vector<uint8_t> raw{};   // bytes of every other file written
  std::vector<uint8_t> preview{};
};

class FakeGphoto2 final : public Gphoto2Library {
 public:
  // The camera's state, shared with every session opened on it.
  struct State {
    FakeCameraSpec spec;
    std::map<std::string, GpWidget> widgets{};
    std::map<std::string, std::vector<uint8_t>> card{};  // "folder/name" → bytes
    std::deque<GpEvent> events;
    int shots = 0;
    bool vanished = false;
    int busy_replies = 0;              // the next N captures answer "camera busy"
    bool corrupt_download = false;     // the next download fails with a checksum error
    std::vector<std::string> calls{};  // "capture", "set iso=400", "download /…/IMG_0001.JPG", "delete …"
    std::function<void()> during_capture{};  // runs inside capture(), e.g. to hold it while a test looks on
    int open_sessions = 0;
  };

  // Known models (what gp_abilities_list_lookup_model accepts); every added camera's model is known.
  void addKnownModel(std::string model);
  std::shared_ptr<State> addCamera(FakeCameraSpec spec);

  StatusOr<std::vector<GpDetected>> autodetect() override;
  StatusOr<std::unique_ptr<Gphoto2Camera>> open(const GpConnection& connection) override;

  std::mutex& mutex() { return mutex_; }

 private:
  std::mutex mutex_;
  std::vector<std::string> known_models_{};
  std::vector<std::shared_ptr<State>> cameras_{};
};

// A radio widget with `choices` and `value`.
GpWidget fakeRadio(std::string name, std::vector<std::string> choices, std::string value);
// A text widget.
GpWidget fakeText(std::string name, std::string value);

}  // namespace mvhsi::drivers
