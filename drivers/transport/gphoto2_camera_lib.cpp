// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/gphoto2_camera_lib.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gphoto2/gphoto2.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>

namespace mvhsi::drivers {

Status gpStatus(int result, std::string_view what, std::string_view detail) {
  if (result >= GP_OK) return OkStatus();
  std::string text = fmt::format("{}: {}", what, gp_result_as_string(result));
  if (!detail.empty()) text += fmt::format(" ({})", detail);
  switch (result) {
    case GP_ERROR_NOT_SUPPORTED:
      return absl::UnimplementedError(text);
    case GP_ERROR_MODEL_NOT_FOUND:
    case GP_ERROR_FILE_NOT_FOUND:
    case GP_ERROR_DIRECTORY_NOT_FOUND:
    case GP_ERROR_UNKNOWN_PORT:
      return absl::NotFoundError(text);
    case GP_ERROR_TIMEOUT:
      return absl::DeadlineExceededError(text);
    case GP_ERROR_CORRUPTED_DATA:
      return absl::DataLossError(text);
    case GP_ERROR_BAD_PARAMETERS:
      return absl::InvalidArgumentError(text);
    case GP_ERROR_CANCEL:
      return absl::AbortedError(text);
    case GP_ERROR_NO_SPACE:
      return absl::ResourceExhaustedError(text);
    case GP_ERROR_IO_LOCK:
    case GP_ERROR_IO_USB_CLAIM:
      return absl::FailedPreconditionError(
          text +
          "; another program holds the camera (gvfs-gphoto2-volume-monitor, gphoto2, a desktop's photo "
          "import): stop it");
    default:
      return absl::UnavailableError(text);
  }
}

namespace {

struct ContextDeleter {
  void operator()(GPContext* c) const { gp_context_unref(c); }
};
struct CameraDeleter {
  void operator()(Camera* c) const { gp_camera_unref(c); }
};
struct FileDeleter {
  void operator()(CameraFile* f) const { gp_file_unref(f); }
};
struct WidgetDeleter {
  void operator()(CameraWidget* w) const { gp_widget_free(w); }
};
struct ListDeleter {
  void operator()(CameraList* l) const { gp_list_free(l); }
};
struct AbilitiesListDeleter {
  void operator()(CameraAbilitiesList* l) const { gp_abilities_list_free(l); }
};
struct PortListDeleter {
  void operator()(GPPortInfoList* l) const { gp_port_info_list_free(l); }
};
using ContextPtr = std::unique_ptr<GPContext, ContextDeleter>;
using CameraPtr = std::unique_ptr<Camera, CameraDeleter>;
using FilePtr = std::unique_ptr<CameraFile, FileDeleter>;
using WidgetPtr = std::unique_ptr<CameraWidget, WidgetDeleter>;
using ListPtr = std::unique_ptr<CameraList, ListDeleter>;
using AbilitiesListPtr = std::unique_ptr<CameraAbilitiesList, AbilitiesListDeleter>;
using PortListPtr = std::unique_ptr<GPPortInfoList, PortListDeleter>;

// A GPContext that keeps the last error text libgphoto2 reports through it.
struct Context {
  ContextPtr ptr{gp_context_new()};
  std::string last_error;
  Context() {
    gp_context_set_error_func(
        ptr.get(),
        [](GPContext*, const char* text, void* self) { static_cast<Context*>(self)->last_error = text; },
        this);
  }
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  GPContext* get() const { return ptr.get(); }
  Status check(int result, std::string_view what) {
    Status st = gpStatus(result, what, last_error);
    last_error.clear();
    return st;
  }
};

ListPtr newList() {
  CameraList* l = nullptr;
  gp_list_new(&l);
  return ListPtr(l);
}

std::vector<std::string> names(CameraList* list) {
  std::vector<std::string> out;
  for (int i = 0; i < gp_list_count(list); ++i) {
    const char* n = nullptr;
    if (gp_list_get_name(list, i, &n) == GP_OK && n) out.emplace_back(n);
  }
  return out;
}

GpWidgetType widgetType(CameraWidgetType t) {
  switch (t) {
    case GP_WIDGET_WINDOW:
      return GpWidgetType::Window;
    case GP_WIDGET_SECTION:
      return GpWidgetType::Section;
    case GP_WIDGET_TEXT:
      return GpWidgetType::Text;
    case GP_WIDGET_RANGE:
      return GpWidgetType::Range;
    case GP_WIDGET_TOGGLE:
      return GpWidgetType::Toggle;
    case GP_WIDGET_RADIO:
      return GpWidgetType::Radio;
    case GP_WIDGET_MENU:
      return GpWidgetType::Menu;
    case GP_WIDGET_BUTTON:
      return GpWidgetType::Button;
    case GP_WIDGET_DATE:
      return GpWidgetType::Date;
  }
  return GpWidgetType::Text;
}

GpWidget readWidget(CameraWidget* w) {
  GpWidget out;
  const char* s = nullptr;
  if (gp_widget_get_name(w, &s) == GP_OK && s) out.name = s;
  if (gp_widget_get_label(w, &s) == GP_OK && s) out.label = s;
  CameraWidgetType type = GP_WIDGET_TEXT;
  gp_widget_get_type(w, &type);
  out.type = widgetType(type);
  int ro = 0;
  gp_widget_get_readonly(w, &ro);
  out.read_only = ro != 0;
  switch (type) {
    case GP_WIDGET_TEXT:
    case GP_WIDGET_RADIO:
    case GP_WIDGET_MENU: {
      char* v = nullptr;
      if (gp_widget_get_value(w, &v) == GP_OK && v) out.value = v;
      if (type != GP_WIDGET_TEXT)
        for (int i = 0; i < gp_widget_count_choices(w); ++i)
          if (gp_widget_get_choice(w, i, &s) == GP_OK && s) out.choices.emplace_back(s);
      break;
    }
    case GP_WIDGET_RANGE: {
      float v = 0;
      gp_widget_get_value(w, &v);
      gp_widget_get_range(w, &out.min, &out.max, &out.step);
      out.value = fmt::format("{:g}", v);
      break;
    }
    case GP_WIDGET_TOGGLE:
    case GP_WIDGET_DATE: {
      int v = 0;
      gp_widget_get_value(w, &v);
      out.value = std::to_string(v);
      break;
    }
    default:
      break;
  }
  return out;
}

void collectLeafNames(CameraWidget* w, std::vector<std::string>& out) {
  const int n = gp_widget_count_children(w);
  if (n == 0) {
    const char* s = nullptr;
    if (gp_widget_get_name(w, &s) == GP_OK && s && *s) out.emplace_back(s);
    return;
  }
  for (int i = 0; i < n; ++i) {
    CameraWidget* child = nullptr;
    if (gp_widget_get_child(w, i, &child) == GP_OK) collectLeafNames(child, out);
  }
}

class LibGphoto2Camera final : public Gphoto2Camera {
 public:
  LibGphoto2Camera(std::unique_ptr<Context> context, CameraPtr camera, GpAbilities abilities,
                   std::string port)
      : context_(std::move(context)),
        camera_(std::move(camera)),
        abilities_(std::move(abilities)),
        port_(std::move(port)) {}
  ~LibGphoto2Camera() override { gp_camera_exit(camera_.get(), context_->get()); }

  const GpAbilities& abilities() const override { return abilities_; }
  std::string port() const override { return port_; }

  StatusOr<std::string> summary() override {
    CameraText text;
    MVHSI_RETURN_IF_ERROR(
        context_->check(gp_camera_get_summary(camera_.get(), &text, context_->get()), "summary"));
    return std::string(text.text);
  }

  StatusOr<GpWidget> widget(std::string_view name) override {
    MVHSI_ASSIGN_OR_RETURN(WidgetPtr w, single(name));
    return readWidget(w.get());
  }

  StatusOr<std::vector<std::string>> widgetNames() override {
    CameraWidget* raw = nullptr;
    MVHSI_RETURN_IF_ERROR(context_->check(gp_camera_get_config(camera_.get(), &raw, context_->get()),
                                          "reading the configuration"));
    WidgetPtr root(raw);
    std::vector<std::string> out;
    collectLeafNames(root.get(), out);
    return out;
  }

  Status setWidget(std::string_view name, std::string_view value) override {
    MVHSI_ASSIGN_OR_RETURN(WidgetPtr w, single(name));
    CameraWidgetType type = GP_WIDGET_TEXT;
    gp_widget_get_type(w.get(), &type);
    const std::string text(value);
    int rc = GP_OK;
    switch (type) {
      case GP_WIDGET_TEXT:
      case GP_WIDGET_RADIO:
      case GP_WIDGET_MENU:
        rc = gp_widget_set_value(w.get(), text.c_str());
        break;
      case GP_WIDGET_RANGE: {
        const float v = std::strtof(text.c_str(), nullptr);
        rc = gp_widget_set_value(w.get(), &v);
        break;
      }
      case GP_WIDGET_TOGGLE:
      case GP_WIDGET_DATE: {
        const int v = std::atoi(text.c_str());
        rc = gp_widget_set_value(w.get(), &v);
        break;
      }
      default:
        return absl::InvalidArgumentError(
            fmt::format("widget '{}' holds no value (a section or button)", name));
    }
    const std::string what = fmt::format("setting {} to '{}'", name, value);
    MVHSI_RETURN_IF_ERROR(context_->check(rc, what));
    return context_->check(
        gp_camera_set_single_config(camera_.get(), std::string(name).c_str(), w.get(), context_->get()),
        what);
  }

  StatusOr<GpFilePath> capture() override {
    CameraFilePath path{};
    MVHSI_RETURN_IF_ERROR(context_->check(
        gp_camera_capture(camera_.get(), GP_CAPTURE_IMAGE, &path, context_->get()), "capture"));
    return GpFilePath{path.folder, path.name};
  }

  Status triggerCapture() override {
    return context_->check(gp_camera_trigger_capture(camera_.get(), context_->get()), "trigger capture");
  }

  StatusOr<GpEvent> waitForEvent(std::chrono::milliseconds timeout) override {
    CameraEventType type = GP_EVENT_TIMEOUT;
    void* data = nullptr;
    const int rc =
        gp_camera_wait_for_event(camera_.get(), int(timeout.count()), &type, &data, context_->get());
    // FILE_ADDED, FOLDER_ADDED, FILE_CHANGED carry a malloc'ed CameraFilePath, UNKNOWN a malloc'ed string.
    std::unique_ptr<void, decltype(&std::free)> owned(data, &std::free);
    MVHSI_RETURN_IF_ERROR(context_->check(rc, "waiting for a camera event"));
    GpEvent e;
    switch (type) {
      case GP_EVENT_TIMEOUT:
        e.type = GpEventType::Timeout;
        break;
      case GP_EVENT_CAPTURE_COMPLETE:
        e.type = GpEventType::CaptureComplete;
        break;
      case GP_EVENT_FILE_ADDED:
        e.type = GpEventType::FileAdded;
        break;
      case GP_EVENT_FOLDER_ADDED:
        e.type = GpEventType::FolderAdded;
        break;
      case GP_EVENT_FILE_CHANGED:
        e.type = GpEventType::FileChanged;
        break;
      default:
        e.type = GpEventType::Unknown;
        break;
    }
    if (data &&
        (type == GP_EVENT_FILE_ADDED || type == GP_EVENT_FOLDER_ADDED || type == GP_EVENT_FILE_CHANGED)) {
      const auto* p = static_cast<const CameraFilePath*>(data);
      e.path = GpFilePath{p->folder, p->name};
    }
    return e;
  }

  StatusOr<std::vector<uint8_t>> capturePreview() override {
    MVHSI_ASSIGN_OR_RETURN(FilePtr f, newFile());
    MVHSI_RETURN_IF_ERROR(
        context_->check(gp_camera_capture_preview(camera_.get(), f.get(), context_->get()), "live view"));
    return bytes(f.get());
  }

  StatusOr<std::vector<std::string>> listFiles(std::string_view folder) override {
    ListPtr l = newList();
    const std::string f(folder);
    // libgphoto2 caches listings in the camera's CameraFilesystem, which would hide files written since the
    // last one (external-release capture polls for them). There is no public call to drop the cache short
    // of the field camlibs use.
    MVHSI_RETURN_IF_ERROR(gpStatus(gp_filesystem_reset(camera_->fs), "resetting the file-system cache"));
    MVHSI_RETURN_IF_ERROR(
        context_->check(gp_camera_folder_list_files(camera_.get(), f.c_str(), l.get(), context_->get()),
                        fmt::format("listing files in {}", folder)));
    return names(l.get());
  }

  StatusOr<std::vector<std::string>> listFolders(std::string_view folder) override {
    ListPtr l = newList();
    const std::string f(folder);
    MVHSI_RETURN_IF_ERROR(
        context_->check(gp_camera_folder_list_folders(camera_.get(), f.c_str(), l.get(), context_->get()),
                        fmt::format("listing folders in {}", folder)));
    return names(l.get());
  }

  StatusOr<std::vector<uint8_t>> download(const GpFilePath& file) override {
    MVHSI_ASSIGN_OR_RETURN(FilePtr f, newFile());
    MVHSI_RETURN_IF_ERROR(
        context_->check(gp_camera_file_get(camera_.get(), file.folder.c_str(), file.name.c_str(),
                                           GP_FILE_TYPE_NORMAL, f.get(), context_->get()),
                        fmt::format("downloading {}/{}", file.folder, file.name)));
    return bytes(f.get());
  }

  Status deleteFile(const GpFilePath& file) override {
    return context_->check(
        gp_camera_file_delete(camera_.get(), file.folder.c_str(), file.name.c_str(), context_->get()),
        fmt::format("deleting {}/{}", file.folder, file.name));
  }

 private:
  StatusOr<WidgetPtr> single(std::string_view name) {
    CameraWidget* raw = nullptr;
    const int rc =
        gp_camera_get_single_config(camera_.get(), std::string(name).c_str(), &raw, context_->get());
    if (rc == GP_ERROR_BAD_PARAMETERS || rc == GP_ERROR_NOT_SUPPORTED) {
      context_->last_error.clear();
      auto all = widgetNames();
      std::string known = all.ok() ? fmt::format("{}", fmt::join(*all, ", ")) : std::string("none");
      return absl::NotFoundError(
          fmt::format("the camera has no config widget '{}' (it has: {})", name, known));
    }
    MVHSI_RETURN_IF_ERROR(context_->check(rc, fmt::format("reading widget {}", name)));
    return WidgetPtr(raw);
  }

  StatusOr<FilePtr> newFile() {
    CameraFile* f = nullptr;
    MVHSI_RETURN_IF_ERROR(gpStatus(gp_file_new(&f), "allocating a file"));
    return FilePtr(f);
  }

  static StatusOr<std::vector<uint8_t>> bytes(CameraFile* f) {
    const char* data = nullptr;
    unsigned long size = 0;
    MVHSI_RETURN_IF_ERROR(gpStatus(gp_file_get_data_and_size(f, &data, &size), "reading a downloaded file"));
    const auto* p = reinterpret_cast<const uint8_t*>(data);
    return std::vector<uint8_t>(p, p + size);
  }

  std::unique_ptr<Context> context_;
  CameraPtr camera_;
  GpAbilities abilities_;
  std::string port_;
};

GpAbilities toAbilities(const CameraAbilities& a) {
  return GpAbilities{.model = a.model,
                     .driver = a.id,
                     .capture_image = (a.operations & GP_OPERATION_CAPTURE_IMAGE) != 0,
                     .trigger_capture = (a.operations & GP_OPERATION_TRIGGER_CAPTURE) != 0,
                     .capture_preview = (a.operations & GP_OPERATION_CAPTURE_PREVIEW) != 0,
                     .config = (a.operations & GP_OPERATION_CONFIG) != 0,
                     .delete_files = (a.file_operations & GP_FILE_OPERATION_DELETE) != 0};
}

// Up to 12 models whose name contains `model`'s first word, for "did you mean".
std::string similarModels(CameraAbilitiesList* list, std::string_view model) {
  std::string word(model.substr(0, model.find_first_of(" :")));
  std::transform(word.begin(), word.end(), word.begin(), ::tolower);
  std::vector<std::string> hits;
  for (int i = 0; i < gp_abilities_list_count(list) && hits.size() < 12; ++i) {
    CameraAbilities a;
    if (gp_abilities_list_get_abilities(list, i, &a) != GP_OK) continue;
    std::string m = a.model;
    std::transform(m.begin(), m.end(), m.begin(), ::tolower);
    if (!word.empty() && m.find(word) != std::string::npos) hits.emplace_back(a.model);
  }
  return hits.empty() ? "none alike" : fmt::format("alike: {}", fmt::join(hits, ", "));
}

}  // namespace

StatusOr<std::vector<GpDetected>> LibGphoto2::autodetect() {
  Context context;
  ListPtr list = newList();
  MVHSI_RETURN_IF_ERROR(
      context.check(gp_camera_autodetect(list.get(), context.get()), "autodetecting cameras"));
  std::vector<GpDetected> out;
  for (int i = 0; i < gp_list_count(list.get()); ++i) {
    const char *name = nullptr, *value = nullptr;
    gp_list_get_name(list.get(), i, &name);
    gp_list_get_value(list.get(), i, &value);
    out.push_back({name ? name : "", value ? value : ""});
  }
  return out;
}

StatusOr<std::unique_ptr<Gphoto2Camera>> LibGphoto2::open(const GpConnection& c) {
  GpConnection want = c;
  if (want.model.empty() || want.port.empty()) {
    MVHSI_ASSIGN_OR_RETURN(std::vector<GpDetected> found, autodetect());
    MVHSI_ASSIGN_OR_RETURN(want, resolveConnection(c, found));
  }
  if (want.port.rfind("disk:", 0) == 0 && !std::filesystem::is_directory(want.port.substr(5)))
    return absl::NotFoundError(fmt::format("port '{}': no such folder", want.port));

  auto context = std::make_unique<Context>();
  CameraAbilitiesList* al = nullptr;
  MVHSI_RETURN_IF_ERROR(gpStatus(gp_abilities_list_new(&al), "abilities list"));
  AbilitiesListPtr abilities_list(al);
  MVHSI_RETURN_IF_ERROR(
      context->check(gp_abilities_list_load(al, context->get()), "loading the camera drivers"));
  const int model_index = gp_abilities_list_lookup_model(al, want.model.c_str());
  if (model_index < 0)
    return absl::NotFoundError(
        fmt::format("libgphoto2 knows no camera model '{}' ({}; `gphoto2 --list-cameras` "
                    "lists them)",
                    want.model, similarModels(al, want.model)));
  CameraAbilities abilities;
  MVHSI_RETURN_IF_ERROR(gpStatus(gp_abilities_list_get_abilities(al, model_index, &abilities), "abilities"));

  GPPortInfoList* pl = nullptr;
  MVHSI_RETURN_IF_ERROR(gpStatus(gp_port_info_list_new(&pl), "port list"));
  PortListPtr port_list(pl);
  MVHSI_RETURN_IF_ERROR(gpStatus(gp_port_info_list_load(pl), "loading the port drivers"));
  const int port_index = gp_port_info_list_lookup_path(pl, want.port.c_str());
  if (port_index < 0)
    return absl::NotFoundError(
        fmt::format("libgphoto2 has no port '{}' (ports look like usb:, usb:001,005, "
                    "usbscsi:/dev/sg1, disk:/path; `gphoto2 --list-ports` lists them)",
                    want.port));
  GPPortInfo port_info;
  MVHSI_RETURN_IF_ERROR(gpStatus(gp_port_info_list_get_info(pl, port_index, &port_info), "port info"));

  Camera* raw = nullptr;
  MVHSI_RETURN_IF_ERROR(gpStatus(gp_camera_new(&raw), "camera"));
  CameraPtr camera(raw);
  MVHSI_RETURN_IF_ERROR(gpStatus(gp_camera_set_abilities(raw, abilities), "setting the model"));
  MVHSI_RETURN_IF_ERROR(gpStatus(gp_camera_set_port_info(raw, port_info), "setting the port"));
  MVHSI_RETURN_IF_ERROR(context->check(gp_camera_init(raw, context->get()),
                                       fmt::format("connecting to {} at {}", want.model, want.port)));
  return std::unique_ptr<Gphoto2Camera>(std::make_unique<LibGphoto2Camera>(
      std::move(context), std::move(camera), toAbilities(abilities), want.port));
}

}  // namespace mvhsi::drivers
