// SPDX-License-Identifier: Apache-2.0
// Typed device properties: every device publishes a PropertySet the daemon can list and set through one
// generic RPC (mvhsi.v1.Devices/SetProperty), so a new device needs no new RPC.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::drivers {

using PropertyValue = std::variant<bool, int64_t, double, std::string>;

enum class PropertyType { Bool, Int, Double, String };

struct PropertyDescriptor {
  std::string name{};  // snake_case, e.g. "exposure_s", "wavelength_nm"
  PropertyType type = PropertyType::Double;
  std::string unit{};         // SI-ish unit string: "s", "nm", "dB", "" for dimensionless
  std::string description{};  // one line, shown by `mvhsictl devices`
  bool read_only = false;
  std::optional<double> min{};  // numeric limits, inclusive
  std::optional<double> max{};
  std::vector<std::string> allowed_values{};  // for enumerations (String properties); empty = any
  // May be set while the device is in use by a capture (e.g. the simulators' fault-injection knobs). Other
  // properties are refused during a capture with FailedPrecondition, so a sweep runs with fixed settings.
  bool settable_while_busy = false;
};

std::string toString(const PropertyValue& value);
std::string_view toString(PropertyType type);

// A registry of properties, each with a getter and (unless read-only) a setter. Set validates type,
// limits and allowed values before calling the setter, so backends only see valid values.
//
// Reading a property never waits for the device: `mvhsictl devices` must answer while a camera is gone (one
// GVCP read on a dead camera blocks for seconds). A getter reads what the backend already holds (its
// settings, a counter) and may fail (StatusOr); a property whose value lives in the device is added with
// addCached() and the backend publishes it with update() whenever it talks to the device anyway.
//
// Thread-safe: the daemon lists and sets properties while a capture uses the device, and a backend may
// publish bounds it learns at open() (setLimits, setAllowedValues) or new values from its own threads.
// Getters and setters run without the set's lock held, so they may call back into the set.
class PropertySet {
 public:
  using Getter = std::function<StatusOr<PropertyValue>()>;
  using Setter = std::function<Status(const PropertyValue&)>;

  // Appends (before the trailing properties); a second add() of a name replaces the first.
  void add(PropertyDescriptor descriptor, Getter getter, Setter setter = {});
  // Like add(), but the property stays after every add()ed one, whenever those are added: a backend's base
  // registers its knobs (the simulators' sim_fault*) before the backend's own properties, yet lists them
  // last.
  void addTrailing(PropertyDescriptor descriptor, Getter getter, Setter setter = {});
  // A property whose value the set keeps: `initial` until the backend calls update(). The setter (if any)
  // talks to the device and calls update() with what the device took.
  void addCached(PropertyDescriptor descriptor, PropertyValue initial, Setter setter = {});
  // The value of a cached property; NotFound for an unknown one, InvalidArgument for a property that is not
  // cached.
  Status update(std::string_view name, PropertyValue value);
  // Bounds learned from the device (at open()): numeric limits, or the values of an enumeration.
  Status setLimits(std::string_view name, std::optional<double> min, std::optional<double> max);
  Status setAllowedValues(std::string_view name, std::vector<std::string> values);

  std::vector<PropertyDescriptor> list() const;
  std::optional<PropertyDescriptor> find(std::string_view name) const;
  // NotFound for an unknown property (the message lists the known ones).
  StatusOr<PropertyValue> get(std::string_view name) const;
  // InvalidArgument (wrong type, unknown enum value), OutOfRange (outside min/max), NotFound (no such
  // property), FailedPrecondition (read-only). Int values are accepted for Double properties.
  Status set(std::string_view name, const PropertyValue& value);
  // Parses `text` as the property's type ("true", "12", "0.25", "lctf") and sets it: what the CLI sends.
  Status setFromString(std::string_view name, std::string_view text);
  // Prefix for error messages ("ccd (sim)"), set by the device that owns the set.
  void setOwner(std::string owner);

 private:
  struct Entry {
    PropertyDescriptor descriptor;
    Getter getter;
    Setter setter;
    std::optional<PropertyValue> cached;  // set for addCached() properties
  };
  void insert(Entry entry, bool trailing);
  Entry* entry(std::string_view name);  // mutex_ held
  const Entry* entry(std::string_view name) const;
  Status notFound(std::string_view name) const;  // mutex_ held
  Status validate(const PropertyDescriptor& d, PropertyValue& v, const PropertyValue& given) const;

  mutable std::mutex mutex_;
  std::vector<Entry> entries_;  // in registration order (trailing ones last): the order clients show them
  size_t trailing_ = 0;         // how many entries at the end came from addTrailing()
  std::string owner_ = "device";
};

// Parses text into a value of `type`; InvalidArgument naming the text otherwise.
StatusOr<PropertyValue> parsePropertyValue(PropertyType type, std::string_view text);

}  // namespace mvhsi::drivers
