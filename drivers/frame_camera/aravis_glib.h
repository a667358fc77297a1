// SPDX-License-Identifier: Apache-2.0
// RAII for the GLib handles the Aravis backend holds: GObject references, GError out-parameters, g_free'd
// strings and signal connections. Every Aravis call that can fail goes through GErrorSlot so no GError leaks.
#pragma once

#include <glib-object.h>

#include <memory>
#include <string>
#include <utility>

namespace mvhsi::drivers::aravis {

struct GObjectUnref {
  void operator()(gpointer object) const {
    if (object) g_object_unref(object);
  }
};
// Owns one reference to a GObject (ArvCamera, ArvStream, ArvBuffer, …).
template <typename T>
using GObjectPtr = std::unique_ptr<T, GObjectUnref>;

struct GFreeDeleter {
  void operator()(gpointer p) const { g_free(p); }
};
// A string the callee allocated with g_malloc (arv_camera_get_pixel_format_as_string is const, but
// dup_* functions are not).
using GCharPtr = std::unique_ptr<char, GFreeDeleter>;

// An out-parameter for `GError**`: pass `slot.out()`, then test `slot` and read message()/domain()/code().
class GErrorSlot {
 public:
  GErrorSlot() = default;
  GErrorSlot(const GErrorSlot&) = delete;
  GErrorSlot& operator=(const GErrorSlot&) = delete;
  ~GErrorSlot() { g_clear_error(&error_); }

  // Clears any previous error, so one slot can serve several calls in a row.
  GError** out() {
    g_clear_error(&error_);
    return &error_;
  }
  explicit operator bool() const { return error_ != nullptr; }
  const GError* get() const { return error_; }
  std::string message() const { return error_ && error_->message ? error_->message : ""; }
  GQuark domain() const { return error_ ? error_->domain : 0; }
  int code() const { return error_ ? error_->code : 0; }

 private:
  GError* error_ = nullptr;
};

// One g_signal_connect, disconnected when destroyed; holds a reference so the instance outlives the handler.
class SignalConnection {
 public:
  SignalConnection() = default;
  SignalConnection(gpointer instance, const char* signal, GCallback callback, gpointer data)
      : instance_(G_OBJECT(g_object_ref(instance))),
        id_(g_signal_connect(instance, signal, callback, data)) {}
  SignalConnection(const SignalConnection&) = delete;
  SignalConnection& operator=(const SignalConnection&) = delete;
  SignalConnection(SignalConnection&& other) noexcept { *this = std::move(other); }
  SignalConnection& operator=(SignalConnection&& other) noexcept {
    if (this != &other) {
      reset();
      instance_ = std::exchange(other.instance_, nullptr);
      id_ = std::exchange(other.id_, 0);
    }
    return *this;
  }
  ~SignalConnection() { reset(); }

  void reset() {
    if (instance_) {
      if (id_ != 0 && g_signal_handler_is_connected(instance_, id_))
        g_signal_handler_disconnect(instance_, id_);
      g_object_unref(instance_);
    }
    instance_ = nullptr;
    id_ = 0;
  }
  bool connected() const { return instance_ != nullptr && id_ != 0; }

 private:
  GObject* instance_ = nullptr;
  gulong id_ = 0;
};

}  // namespace mvhsi::drivers::aravis
