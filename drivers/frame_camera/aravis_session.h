// SPDX-License-Identifier: Apache-2.0
// One connection to one GenICam camera through Aravis: finds it by name, serial or address, refuses it when
// another application controls it, and reports Aravis' control-lost signal. The session owns the ArvCamera;
// it is not thread-safe (neither is Aravis' GenICam tree): its owner serialises every call.
#pragma once

#include <arv.h>

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "drivers/frame_camera/aravis_features.h"
#include "drivers/frame_camera/aravis_glib.h"

namespace mvhsi::drivers::aravis {

enum class Transport { GigEVision, Usb3Vision, Fake };
std::string_view toString(Transport transport);

struct ConnectOptions {
  std::string camera;                  // Aravis device id, serial number, IP address or MAC address
  bool enable_fake_interface = false;  // Aravis' in-process "Fake" interface (camera "Fake_1"), for tests
};

// What Aravis' device list shows about one camera.
struct DiscoveredCamera {
  std::string id, physical_id, address, vendor, model, serial, protocol;
};
// Every camera Aravis finds now (GigE Vision discovery takes about a second).
std::vector<DiscoveredCamera> discoverCameras(bool enable_fake_interface);

class Session {
 public:
  // Called from Aravis' heartbeat thread when the GigE Vision camera stops answering or another host takes
  // control. Must not call back into the session.
  using LostCallback = std::function<void()>;

  // NotFound when no camera matches (the message lists the cameras seen), Unavailable when it does not
  // answer or another application holds its control channel.
  static StatusOr<std::unique_ptr<Session>> connect(const ConnectOptions& options, LostCallback on_lost);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  ArvCamera* camera() const { return camera_.get(); }
  ArvDevice* device() const { return arv_camera_get_device(camera_.get()); }
  Features& features() { return features_; }
  const Features& features() const { return features_; }

  Transport transport() const { return transport_; }
  // The name Aravis opened the camera by (the `camera` option, or the id discovery found for a serial).
  const std::string& deviceId() const { return device_id_; }
  const std::string& vendor() const { return vendor_; }
  const std::string& model() const { return model_; }
  const std::string& serial() const { return serial_; }
  const std::string& firmware() const { return firmware_; }

  // Set once control-lost fired; everything after that is Unavailable.
  bool lost() const { return lost_->load(); }

 private:
  Session() = default;
  static void onControlLost(ArvDevice* device, gpointer data);

  GObjectPtr<ArvCamera> camera_;
  Features features_{nullptr};
  Transport transport_ = Transport::GigEVision;
  std::string device_id_, vendor_, model_, serial_, firmware_;
  // Shared with the signal handler's closure so the flag outlives a late signal.
  struct LostState {
    std::atomic<bool> flag{false};
    LostCallback callback;
    bool load() const { return flag.load(); }
  };
  std::shared_ptr<LostState> lost_ = std::make_shared<LostState>();
  SignalConnection control_lost_;
};

}  // namespace mvhsi::drivers::aravis
