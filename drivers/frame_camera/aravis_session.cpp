// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/aravis_session.h"

#include <arpa/inet.h>
#include <fmt/format.h>

#include "drivers/frame_camera/aravis_error.h"

namespace mvhsi::drivers::aravis {

std::string_view toString(Transport transport) {
  switch (transport) {
    case Transport::GigEVision:
      return "GigE Vision";
    case Transport::Usb3Vision:
      return "USB3 Vision";
    case Transport::Fake:
      return "Aravis Fake";
  }
  return "?";
}

namespace {
std::string copy(const char* s) { return s ? s : ""; }

std::string describe(const std::vector<DiscoveredCamera>& cameras) {
  if (cameras.empty())
    return "Aravis found no camera (check the cable, power and the host's network address)";
  std::string out = "cameras found:";
  for (const auto& c : cameras)
    out += fmt::format(" '{}' (serial {}, {} {}, {})", c.id, c.serial.empty() ? "?" : c.serial, c.protocol,
                       c.address, c.model);
  return out;
}

// The device id of the one discovered camera whose serial, address or physical id is `name`.
StatusOr<std::string> resolveByDiscovery(const std::string& name, bool enable_fake) {
  const std::vector<DiscoveredCamera> cameras = discoverCameras(enable_fake);
  std::vector<const DiscoveredCamera*> matches;
  for (const auto& c : cameras)
    if (c.id == name || c.serial == name || c.address == name || c.physical_id == name) matches.push_back(&c);
  if (matches.size() == 1) return matches.front()->id;
  if (matches.empty()) return absl::NotFoundError(fmt::format("no camera '{}': {}", name, describe(cameras)));
  return absl::InvalidArgumentError(fmt::format("'{}' matches {} cameras; name one by its Aravis id: {}",
                                                name, matches.size(), describe(cameras)));
}

bool isIpv4Address(const std::string& name) {
  in_addr address{};
  return ::inet_pton(AF_INET, name.c_str(), &address) == 1;
}

std::string optionalString(Features& f, const char* name) {
  if (!f.has(name)) return "";
  auto v = f.getEnum(name);
  return v.ok() ? *v : "";
}
}  // namespace

std::vector<DiscoveredCamera> discoverCameras(bool enable_fake_interface) {
  if (enable_fake_interface) arv_enable_interface("Fake");
  arv_update_device_list();
  std::vector<DiscoveredCamera> out;
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i)
    out.push_back({copy(arv_get_device_id(i)), copy(arv_get_device_physical_id(i)),
                   copy(arv_get_device_address(i)), copy(arv_get_device_vendor(i)),
                   copy(arv_get_device_model(i)), copy(arv_get_device_serial_nbr(i)),
                   copy(arv_get_device_protocol(i))});
  return out;
}

StatusOr<std::unique_ptr<Session>> Session::connect(const ConnectOptions& options, LostCallback on_lost) {
  if (options.camera.empty())
    return absl::InvalidArgumentError("no camera named (give its Aravis id, serial number or IP address)");
  if (options.enable_fake_interface) arv_enable_interface("Fake");
  std::unique_ptr<Session> s(new Session());
  GErrorSlot error;
  // Direct first: an id or address opens without waiting for a full discovery round.
  s->camera_.reset(arv_camera_new(options.camera.c_str(), error.out()));
  s->device_id_ = options.camera;
  if (!s->camera_) {
    const Status direct = statusFrom(error, fmt::format("opening camera '{}'", options.camera));
    if (direct.code() != absl::StatusCode::kNotFound) return direct;
    // Aravis asked that address itself; a broadcast discovery would reach no more (and leave the subnet).
    if (isIpv4Address(options.camera))
      return absl::NotFoundError(fmt::format(
          "no GigE Vision camera answers at {} (check its power, cable and address; `arv-tool-0.8` lists the "
          "cameras the host sees)",
          options.camera));
    MVHSI_ASSIGN_OR_RETURN(const std::string id,
                           resolveByDiscovery(options.camera, options.enable_fake_interface));
    s->camera_.reset(arv_camera_new(id.c_str(), error.out()));
    s->device_id_ = id;
    if (!s->camera_) return statusFrom(error, fmt::format("opening camera '{}' ({})", options.camera, id));
  }
  ArvCamera* cam = s->camera_.get();
  ArvDevice* device = arv_camera_get_device(cam);
  s->transport_ = arv_camera_is_gv_device(cam)   ? Transport::GigEVision
                  : arv_camera_is_uv_device(cam) ? Transport::Usb3Vision
                                                 : Transport::Fake;
  if (s->transport_ == Transport::GigEVision && !arv_gv_device_is_controller(ARV_GV_DEVICE(device)))
    return absl::UnavailableError(fmt::format(
        "camera '{}' is controlled by another application (GigE Vision control channel privilege): close "
        "it (arv-viewer, another mvhsid); the camera frees the channel a few seconds after that "
        "application's heartbeat stops",
        options.camera));
  // Out-of-range or read-only writes fail instead of being written to the registers unchecked.
  arv_camera_set_range_check_policy(cam, ARV_RANGE_CHECK_POLICY_ENABLE);
  arv_camera_set_access_check_policy(cam, ARV_ACCESS_CHECK_POLICY_ENABLE);
  s->features_ = Features(device);
  s->vendor_ = copy(arv_camera_get_vendor_name(cam, nullptr));
  s->model_ = copy(arv_camera_get_model_name(cam, nullptr));
  s->serial_ = copy(arv_camera_get_device_serial_number(cam, nullptr));
  s->firmware_ = optionalString(s->features_, "DeviceFirmwareVersion");
  if (s->firmware_.empty()) s->firmware_ = optionalString(s->features_, "DeviceVersion");
  s->lost_->callback = std::move(on_lost);
  s->control_lost_ =
      SignalConnection(device, "control-lost", G_CALLBACK(&Session::onControlLost), s->lost_.get());
  return s;
}

void Session::onControlLost(ArvDevice* /*device*/, gpointer data) {
  auto* state = static_cast<LostState*>(data);
  if (state->flag.exchange(true)) return;
  if (state->callback) state->callback();
}

Session::~Session() {
  // The handler first, then the camera (whose device joins its heartbeat thread, so no emission is still
  // running), then the state the handler used.
  control_lost_.reset();
  camera_.reset();
}

}  // namespace mvhsi::drivers::aravis
