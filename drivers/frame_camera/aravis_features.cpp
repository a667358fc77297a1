// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/aravis_features.h"

#include <fmt/format.h>

#include "drivers/frame_camera/aravis_error.h"
#include "drivers/frame_camera/aravis_glib.h"

namespace mvhsi::drivers::aravis {

namespace {
std::string feature(std::string_view name) { return fmt::format("feature '{}'", name); }
}  // namespace

bool Features::has(std::string_view name) const {
  const std::string n(name);
  GErrorSlot error;
  if (arv_device_get_feature(device_, n.c_str()) == nullptr) return false;
  return arv_device_is_feature_available(device_, n.c_str(), error.out()) && !error;
}

std::optional<std::string> Features::firstOf(std::initializer_list<std::string_view> names) const {
  for (std::string_view name : names)
    if (has(name)) return std::string(name);
  return std::nullopt;
}

Status Features::setEnum(std::string_view name, std::string_view entry) {
  const std::string n(name), e(entry);
  GErrorSlot error;
  arv_device_set_string_feature_value(device_, n.c_str(), e.c_str(), error.out());
  return statusFrom(error, fmt::format("setting {} to '{}'", feature(name), entry));
}

StatusOr<std::string> Features::getEnum(std::string_view name) const {
  const std::string n(name);
  GErrorSlot error;
  const char* value = arv_device_get_string_feature_value(device_, n.c_str(), error.out());
  MVHSI_RETURN_IF_ERROR(statusFrom(error, "reading " + feature(name)));
  return std::string(value ? value : "");
}

std::vector<std::string> Features::enumEntries(std::string_view name) const {
  const std::string n(name);
  GErrorSlot error;
  guint count = 0;
  const char** entries =
      arv_device_dup_available_enumeration_feature_values_as_strings(device_, n.c_str(), &count, error.out());
  std::vector<std::string> out;
  if (entries != nullptr) {
    for (guint i = 0; i < count; ++i)
      if (entries[i]) out.emplace_back(entries[i]);
    g_free(entries);  // the array only: the strings belong to the GenICam tree
  }
  return out;
}

bool Features::hasEnumEntry(std::string_view name, std::string_view entry) const {
  for (const std::string& e : enumEntries(name))
    if (e == entry) return true;
  return false;
}

Status Features::setFloat(std::string_view name, double value) {
  const std::string n(name);
  GErrorSlot error;
  arv_device_set_float_feature_value(device_, n.c_str(), value, error.out());
  return statusFrom(error, fmt::format("setting {} to {}", feature(name), value));
}

StatusOr<double> Features::getFloat(std::string_view name) const {
  const std::string n(name);
  GErrorSlot error;
  const double value = arv_device_get_float_feature_value(device_, n.c_str(), error.out());
  MVHSI_RETURN_IF_ERROR(statusFrom(error, "reading " + feature(name)));
  return value;
}

StatusOr<Bounds<double>> Features::floatBounds(std::string_view name) const {
  const std::string n(name);
  GErrorSlot error;
  Bounds<double> b;
  arv_device_get_float_feature_bounds(device_, n.c_str(), &b.min, &b.max, error.out());
  MVHSI_RETURN_IF_ERROR(statusFrom(error, "reading the bounds of " + feature(name)));
  return b;
}

Status Features::setInt(std::string_view name, int64_t value) {
  const std::string n(name);
  GErrorSlot error;
  arv_device_set_integer_feature_value(device_, n.c_str(), value, error.out());
  return statusFrom(error, fmt::format("setting {} to {}", feature(name), value));
}

StatusOr<int64_t> Features::getInt(std::string_view name) const {
  const std::string n(name);
  GErrorSlot error;
  const int64_t value = arv_device_get_integer_feature_value(device_, n.c_str(), error.out());
  MVHSI_RETURN_IF_ERROR(statusFrom(error, "reading " + feature(name)));
  return value;
}

StatusOr<Bounds<int64_t>> Features::intBounds(std::string_view name) const {
  const std::string n(name);
  GErrorSlot error;
  gint64 min = 0, max = 0;
  arv_device_get_integer_feature_bounds(device_, n.c_str(), &min, &max, error.out());
  MVHSI_RETURN_IF_ERROR(statusFrom(error, "reading the bounds of " + feature(name)));
  return Bounds<int64_t>{min, max};
}

int64_t Features::intIncrement(std::string_view name) const {
  const std::string n(name);
  GErrorSlot error;
  const int64_t inc = arv_device_get_integer_feature_increment(device_, n.c_str(), error.out());
  return error || inc < 1 ? 1 : inc;
}

Status Features::execute(std::string_view command) {
  const std::string n(command);
  GErrorSlot error;
  arv_device_execute_command(device_, n.c_str(), error.out());
  return statusFrom(error, "executing " + feature(command));
}

Status Features::setFromString(std::string_view name, std::string_view value) {
  const std::string n(name), v(value);
  ArvGcNode* node = arv_device_get_feature(device_, n.c_str());
  if (node == nullptr || !ARV_IS_GC_FEATURE_NODE(node))
    return absl::NotFoundError(fmt::format("the camera has no {}", feature(name)));
  GErrorSlot error;
  if (ARV_IS_GC_COMMAND(node)) {
    if (value != "execute")
      return absl::InvalidArgumentError(
          fmt::format("{} is a command: its value must be 'execute', got '{}'", feature(name), value));
    arv_gc_command_execute(ARV_GC_COMMAND(node), error.out());
    return statusFrom(error, "executing " + feature(name));
  }
  arv_gc_feature_node_set_value_from_string(ARV_GC_FEATURE_NODE(node), v.c_str(), error.out());
  return statusFrom(error, fmt::format("setting {} to '{}'", feature(name), value));
}

Status Features::probe() const {
  // 0x0a00: GigE Vision bootstrap register "Control Channel Privilege"; readable by any client.
  constexpr guint64 kGvPrivilegeRegister = 0x0a00;
  GErrorSlot error;
  guint32 value = 0;
  if (ARV_IS_GV_DEVICE(device_)) {
    arv_device_read_register(device_, kGvPrivilegeRegister, &value, error.out());
  } else {
    // Other transports have no common bootstrap register to read; reading a mandatory feature goes
    // through the same transport.
    arv_device_get_integer_feature_value(device_, "Width", error.out());
  }
  return statusFrom(error, "the camera did not answer a register read");
}

}  // namespace mvhsi::drivers::aravis
