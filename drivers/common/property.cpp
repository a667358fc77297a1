// SPDX-License-Identifier: Apache-2.0
#include "drivers/common/property.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>

namespace mvhsi::drivers {

std::string toString(const PropertyValue& value) {
  return std::visit(
      [](const auto& v) -> std::string {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, bool>) {
          return v ? "true" : "false";
        } else if constexpr (std::is_same_v<T, std::string>) {
          return v;
        } else {
          return fmt::format("{}", v);
        }
      },
      value);
}

std::string_view toString(PropertyType type) {
  switch (type) {
    case PropertyType::Bool:
      return "bool";
    case PropertyType::Int:
      return "int";
    case PropertyType::Double:
      return "double";
    case PropertyType::String:
      return "string";
  }
  return "?";
}

StatusOr<PropertyValue> parsePropertyValue(PropertyType type, std::string_view text) {
  switch (type) {
    case PropertyType::Bool:
      if (text == "true" || text == "1" || text == "on" || text == "yes") return PropertyValue(true);
      if (text == "false" || text == "0" || text == "off" || text == "no") return PropertyValue(false);
      return absl::InvalidArgumentError(fmt::format("'{}' is not a boolean (use true or false)", text));
    case PropertyType::Int: {
      int64_t v = 0;
      auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
      if (ec != std::errc() || ptr != text.data() + text.size())
        return absl::InvalidArgumentError(fmt::format("'{}' is not an integer", text));
      return PropertyValue(v);
    }
    case PropertyType::Double: {
      // std::from_chars for double is in g++ 12's libstdc++.
      double v = 0;
      auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
      if (ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(v))
        return absl::InvalidArgumentError(fmt::format("'{}' is not a number", text));
      return PropertyValue(v);
    }
    case PropertyType::String:
      return PropertyValue(std::string(text));
  }
  return absl::InternalError("unknown property type");
}

void PropertySet::add(PropertyDescriptor descriptor, Getter getter, Setter setter) {
  insert(Entry{std::move(descriptor), std::move(getter), std::move(setter), std::nullopt}, false);
}

void PropertySet::addTrailing(PropertyDescriptor descriptor, Getter getter, Setter setter) {
  insert(Entry{std::move(descriptor), std::move(getter), std::move(setter), std::nullopt}, true);
}

void PropertySet::addCached(PropertyDescriptor descriptor, PropertyValue initial, Setter setter) {
  insert(Entry{std::move(descriptor), Getter(), std::move(setter), std::move(initial)}, false);
}

void PropertySet::setOwner(std::string owner) {
  std::lock_guard lock(mutex_);
  owner_ = std::move(owner);
}

void PropertySet::insert(Entry entry, bool trailing) {
  if (!entry.setter) entry.descriptor.read_only = true;
  std::lock_guard lock(mutex_);
  if (Entry* e = this->entry(entry.descriptor.name)) {  // re-registration replaces (backends may refine one)
    *e = std::move(entry);
    return;
  }
  if (trailing) {
    entries_.push_back(std::move(entry));
    ++trailing_;
  } else {
    entries_.insert(entries_.end() - std::ptrdiff_t(trailing_), std::move(entry));
  }
}

PropertySet::Entry* PropertySet::entry(std::string_view name) {
  for (auto& e : entries_)
    if (e.descriptor.name == name) return &e;
  return nullptr;
}

const PropertySet::Entry* PropertySet::entry(std::string_view name) const {
  for (const auto& e : entries_)
    if (e.descriptor.name == name) return &e;
  return nullptr;
}

Status PropertySet::notFound(std::string_view name) const {
  std::string known;
  for (const auto& e : entries_) known += (known.empty() ? "" : ", ") + e.descriptor.name;
  return absl::NotFoundError(fmt::format("{}: no property '{}' (known: {})", owner_, name, known));
}

Status PropertySet::update(std::string_view name, PropertyValue value) {
  std::lock_guard lock(mutex_);
  Entry* e = entry(name);
  if (!e) return notFound(name);
  if (!e->cached)
    return absl::InvalidArgumentError(fmt::format("{}: property '{}' is not cached", owner_, name));
  e->cached = std::move(value);
  return OkStatus();
}

Status PropertySet::setLimits(std::string_view name, std::optional<double> min, std::optional<double> max) {
  std::lock_guard lock(mutex_);
  Entry* e = entry(name);
  if (!e) return notFound(name);
  e->descriptor.min = min;
  e->descriptor.max = max;
  return OkStatus();
}

Status PropertySet::setAllowedValues(std::string_view name, std::vector<std::string> values) {
  std::lock_guard lock(mutex_);
  Entry* e = entry(name);
  if (!e) return notFound(name);
  e->descriptor.allowed_values = std::move(values);
  return OkStatus();
}

std::vector<PropertyDescriptor> PropertySet::list() const {
  std::lock_guard lock(mutex_);
  std::vector<PropertyDescriptor> out;
  out.reserve(entries_.size());
  for (const auto& e : entries_) out.push_back(e.descriptor);
  return out;
}

std::optional<PropertyDescriptor> PropertySet::find(std::string_view name) const {
  std::lock_guard lock(mutex_);
  const Entry* e = entry(name);
  if (!e) return std::nullopt;
  return e->descriptor;
}

StatusOr<PropertyValue> PropertySet::get(std::string_view name) const {
  Getter getter;
  {
    std::lock_guard lock(mutex_);
    const Entry* e = entry(name);
    if (!e) return notFound(name);
    if (e->cached) return *e->cached;
    getter = e->getter;
  }
  return getter();
}

Status PropertySet::set(std::string_view name, const PropertyValue& value) {
  PropertyDescriptor d;
  Setter setter;
  {
    std::lock_guard lock(mutex_);
    const Entry* e = entry(name);
    if (!e) return notFound(name);
    if (e->descriptor.read_only || !e->setter)
      return absl::FailedPreconditionError(fmt::format("{}: property '{}' is read-only", owner_, name));
    d = e->descriptor;
    setter = e->setter;
  }
  PropertyValue v = value;
  MVHSI_RETURN_IF_ERROR(validate(d, v, value));
  return setter(v);
}

// Checks `v` (a copy of `given`, converted from int for Double properties) against the descriptor.
Status PropertySet::validate(const PropertyDescriptor& d, PropertyValue& v,
                             const PropertyValue& given) const {
  std::string owner;
  {
    std::lock_guard lock(mutex_);
    owner = owner_;
  }
  const std::string& name = d.name;
  switch (d.type) {
    case PropertyType::Bool:
      if (!std::holds_alternative<bool>(v))
        return absl::InvalidArgumentError(
            fmt::format("{}: property '{}' takes a bool, got '{}'", owner, name, toString(v)));
      break;
    case PropertyType::Int:
      if (!std::holds_alternative<int64_t>(v))
        return absl::InvalidArgumentError(
            fmt::format("{}: property '{}' takes an integer, got '{}'", owner, name, toString(v)));
      break;
    case PropertyType::Double:
      if (std::holds_alternative<int64_t>(v)) v = static_cast<double>(std::get<int64_t>(v));
      if (!std::holds_alternative<double>(v) || !std::isfinite(std::get<double>(v)))
        return absl::InvalidArgumentError(
            fmt::format("{}: property '{}' takes a number, got '{}'", owner, name, toString(given)));
      break;
    case PropertyType::String:
      if (!std::holds_alternative<std::string>(v))
        return absl::InvalidArgumentError(
            fmt::format("{}: property '{}' takes a string, got '{}'", owner, name, toString(v)));
      if (!d.allowed_values.empty()) {
        bool ok = false;
        for (const auto& a : d.allowed_values) ok = ok || a == std::get<std::string>(v);
        if (!ok) {
          std::string allowed;
          for (const auto& a : d.allowed_values) allowed += (allowed.empty() ? "" : "|") + a;
          return absl::InvalidArgumentError(fmt::format("{}: property '{}' must be one of {}, got '{}'",
                                                        owner, name, allowed, std::get<std::string>(v)));
        }
      }
      break;
  }
  if (d.type == PropertyType::Int || d.type == PropertyType::Double) {
    const double x = d.type == PropertyType::Int ? double(std::get<int64_t>(v)) : std::get<double>(v);
    if ((d.min && x < *d.min) || (d.max && x > *d.max)) {
      return absl::OutOfRangeError(fmt::format("{}: property '{}' must be within [{}, {}]{}, got {}", owner,
                                               name, d.min ? fmt::format("{}", *d.min) : "-inf",
                                               d.max ? fmt::format("{}", *d.max) : "inf",
                                               d.unit.empty() ? "" : " " + d.unit, toString(v)));
    }
  }
  return OkStatus();
}

Status PropertySet::setFromString(std::string_view name, std::string_view text) {
  std::optional<PropertyDescriptor> d = find(name);
  if (!d) {
    std::lock_guard lock(mutex_);
    return notFound(name);
  }
  auto parsed = parsePropertyValue(d->type, text);
  if (!parsed.ok()) {
    std::lock_guard lock(mutex_);
    return annotate(parsed.status(), fmt::format("{}: property '{}'", owner_, name));
  }
  return set(name, *parsed);
}

}  // namespace mvhsi::drivers
