// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/gphoto2_camera_fake.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>

namespace mvhsi::drivers {

GpWidget fakeRadio(std::string name, std::vector<std::string> choices, std::string value) {
  return GpWidget{
      .name = name, .label = name, .type = GpWidgetType::Radio, .value = value, .choices = choices};
}

GpWidget fakeText(std::string name, std::string value) {
  return GpWidget{.name = name, .label = name, .type = GpWidgetType::Text, .value = value};
}

namespace {

// Error texts as libgphoto2 gives them (gp_result_as_string), so messages read as they will on a camera.
Status vanished(std::string_view what) {
  return absl::UnavailableError(fmt::format("{}: I/O problem (the camera has gone)", what));
}

class FakeCamera final : public Gphoto2Camera {
 public:
  FakeCamera(std::mutex& mutex, std::shared_ptr<FakeGphoto2::State> state)
      : mutex_(mutex), s_(std::move(state)) {
    ++s_->open_sessions;
  }
  ~FakeCamera() override {
    std::lock_guard lock(mutex_);
    --s_->open_sessions;
  }

  const GpAbilities& abilities() const override { return s_->spec.abilities; }
  std::string port() const override { return s_->spec.port; }

  StatusOr<std::string> summary() override {
    std::lock_guard lock(mutex_);
    if (s_->vanished) return vanished("summary");
    return s_->spec.summary;
  }

  StatusOr<GpWidget> widget(std::string_view name) override {
    std::lock_guard lock(mutex_);
    if (s_->vanished) return vanished(fmt::format("reading widget {}", name));
    auto it = s_->widgets.find(std::string(name));
    if (it == s_->widgets.end()) return noWidget(name);
    return it->second;
  }

  StatusOr<std::vector<std::string>> widgetNames() override {
    std::lock_guard lock(mutex_);
    if (s_->vanished) return vanished("reading the configuration");
    std::vector<std::string> out;
    for (const auto& [n, w] : s_->widgets) out.push_back(n);
    return out;
  }

  Status setWidget(std::string_view name, std::string_view value) override {
    std::lock_guard lock(mutex_);
    const std::string what = fmt::format("setting {} to '{}'", name, value);
    if (s_->vanished) return vanished(what);
    auto it = s_->widgets.find(std::string(name));
    if (it == s_->widgets.end()) return noWidget(name);
    GpWidget& w = it->second;
    if (w.read_only) return absl::UnavailableError(what + ": Unspecified error (the widget is read-only)");
    if ((w.type == GpWidgetType::Radio || w.type == GpWidgetType::Menu) &&
        std::find(w.choices.begin(), w.choices.end(), value) == w.choices.end())
      return absl::InvalidArgumentError(what + ": Bad parameters");
    w.value = std::string(value);
    s_->calls.push_back(fmt::format("set {}={}", name, value));
    return OkStatus();
  }

  StatusOr<GpFilePath> capture() override {
    std::lock_guard lock(mutex_);
    if (s_->vanished) return vanished("capture");
    if (!s_->spec.abilities.capture_image) return absl::UnimplementedError("capture: Unsupported operation");
    MVHSI_RETURN_IF_ERROR(busy("capture"));
    s_->calls.push_back("capture");
    if (s_->during_capture) s_->during_capture();
    std::vector<GpFilePath> files = shoot();
    if (files.empty()) return absl::UnavailableError("capture: Unspecified error (unknown image format)");
    for (size_t i = 1; i < files.size(); ++i) s_->events.push_back({GpEventType::FileAdded, files[i]});
    s_->events.push_back({GpEventType::CaptureComplete, {}});
    return files.front();
  }

  Status triggerCapture() override {
    std::lock_guard lock(mutex_);
    if (s_->vanished) return vanished("trigger capture");
    if (!s_->spec.abilities.trigger_capture)
      return absl::UnimplementedError("trigger capture: Unsupported operation");
    MVHSI_RETURN_IF_ERROR(busy("trigger capture"));
    s_->calls.push_back("trigger");
    for (const GpFilePath& f : shoot()) s_->events.push_back({GpEventType::FileAdded, f});
    s_->events.push_back({GpEventType::CaptureComplete, {}});
    return OkStatus();
  }

  StatusOr<GpEvent> waitForEvent(std::chrono::milliseconds) override {
    std::lock_guard lock(mutex_);
    if (s_->vanished) return vanished("waiting for a camera event");
    if (s_->events.empty()) return GpEvent{};
    GpEvent e = s_->events.front();
    s_->events.pop_front();
    return e;
  }

  StatusOr<std::vector<uint8_t>> capturePreview() override {
    std::lock_guard lock(mutex_);
    if (s_->vanished) return vanished("live view");
    if (!s_->spec.abilities.capture_preview)
      return absl::UnimplementedError("live view: Unsupported operation");
    return s_->spec.preview;
  }

  StatusOr<std::vector<std::string>> listFiles(std::string_view folder) override {
    std::lock_guard lock(mutex_);
    if (s_->vanished) return vanished(fmt::format("listing files in {}", folder));
    std::vector<std::string> out;
    for (const auto& [key, bytes] : s_->card) {
      const size_t slash = key.rfind('/');
      if (key.substr(0, slash == 0 ? 1 : slash) == folder) out.push_back(key.substr(slash + 1));
    }
    return out;
  }

  StatusOr<std::vector<std::string>> listFolders(std::string_view folder) override {
    std::lock_guard lock(mutex_);
    if (s_->vanished) return vanished(fmt::format("listing folders in {}", folder));
    return std::vector<std::string>{};
  }

  StatusOr<std::vector<uint8_t>> download(const GpFilePath& file) override {
    std::lock_guard lock(mutex_);
    const std::string what = fmt::format("downloading {}/{}", file.folder, file.name);
    if (s_->vanished) return vanished(what);
    s_->calls.push_back("download " + key(file));
    auto it = s_->card.find(key(file));
    if (it == s_->card.end()) return absl::NotFoundError(what + ": File not found");
    if (s_->corrupt_download) {
      s_->corrupt_download = false;
      return absl::DataLossError(what + ": Corrupted data");
    }
    return it->second;
  }

  Status deleteFile(const GpFilePath& file) override {
    std::lock_guard lock(mutex_);
    const std::string what = fmt::format("deleting {}/{}", file.folder, file.name);
    if (s_->vanished) return vanished(what);
    if (!s_->spec.abilities.delete_files) return absl::UnimplementedError(what + ": Unsupported operation");
    s_->calls.push_back("delete " + key(file));
    if (s_->card.erase(key(file)) == 0) return absl::NotFoundError(what + ": File not found");
    return OkStatus();
  }

 private:
  static std::string key(const GpFilePath& f) {
    return f.folder == "/" ? "/" + f.name : f.folder + "/" + f.name;
  }

  Status noWidget(std::string_view name) const {
    std::vector<std::string> names;
    for (const auto& [n, w] : s_->widgets) names.push_back(n);
    return absl::NotFoundError(
        fmt::format("the camera has no config widget '{}' (it has: {})", name, fmt::join(names, ", ")));
  }

  Status busy(std::string_view what) {
    if (s_->busy_replies <= 0) return OkStatus();
    --s_->busy_replies;
    return absl::UnavailableError(fmt::format("{}: I/O in progress (camera busy)", what));
  }

  std::vector<GpFilePath> shoot() {
    const FakeCameraSpec& spec = s_->spec;
    auto fmt_it = s_->widgets.find(spec.format_widget);
    const std::string format = fmt_it == s_->widgets.end() ? "" : fmt_it->second.value;
    auto files_it = spec.files_per_format.find(format);
    if (files_it == spec.files_per_format.end()) return {};
    const std::string stem = fmt::format(fmt::runtime(spec.name_pattern), ++s_->shots);
    std::vector<GpFilePath> out;
    for (const std::string& ext : files_it->second) {
      GpFilePath f{spec.folder, stem + "." + ext};
      std::string lower = ext;
      std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
      s_->card[key(f)] = lower == "jpg" || lower == "jpeg" ? spec.jpeg : spec.raw;
      out.push_back(f);
    }
    return out;
  }

  std::mutex& mutex_;
  std::shared_ptr<FakeGphoto2::State> s_;
};

}  // namespace

void FakeGphoto2::addKnownModel(std::string model) {
  std::lock_guard lock(mutex_);
  known_models_.push_back(std::move(model));
}

std::shared_ptr<FakeGphoto2::State> FakeGphoto2::addCamera(FakeCameraSpec spec) {
  std::lock_guard lock(mutex_);
  auto s = std::make_shared<State>();
  for (const GpWidget& w : spec.widgets) s->widgets[w.name] = w;
  s->spec = std::move(spec);
  known_models_.push_back(s->spec.abilities.model);
  cameras_.push_back(s);
  return s;
}

StatusOr<std::vector<GpDetected>> FakeGphoto2::autodetect() {
  std::lock_guard lock(mutex_);
  std::vector<GpDetected> out;
  for (const auto& c : cameras_)
    if (c->spec.autodetected && !c->vanished) out.push_back({c->spec.abilities.model, c->spec.port});
  return out;
}

StatusOr<std::unique_ptr<Gphoto2Camera>> FakeGphoto2::open(const GpConnection& connection) {
  GpConnection want = connection;
  if (want.model.empty() || want.port.empty()) {
    MVHSI_ASSIGN_OR_RETURN(std::vector<GpDetected> found, autodetect());
    MVHSI_ASSIGN_OR_RETURN(want, resolveConnection(connection, found));
  }
  std::lock_guard lock(mutex_);
  if (std::find(known_models_.begin(), known_models_.end(), want.model) == known_models_.end())
    return absl::NotFoundError(fmt::format(
        "libgphoto2 knows no camera model '{}' (`gphoto2 --list-cameras` lists them)", want.model));
  for (const auto& c : cameras_) {
    if (c->spec.port != want.port || c->vanished) continue;
    return std::unique_ptr<Gphoto2Camera>(std::make_unique<FakeCamera>(mutex_, c));
  }
  return absl::UnavailableError(fmt::format(
      "connecting to {} at {}: Could not find the requested device on the USB port", want.model, want.port));
}

}  // namespace mvhsi::drivers
