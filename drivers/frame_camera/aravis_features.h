// SPDX-License-Identifier: Apache-2.0
// Typed access to a camera's GenICam features with Status errors that name the feature. Not thread-safe
// (Aravis' GenICam tree is not): the caller holds the camera's control lock.
#pragma once

#include <arv.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::drivers::aravis {

template <typename T>
struct Bounds {
  T min{};
  T max{};
};

class Features {
 public:
  explicit Features(ArvDevice* device) : device_(device) {}

  // Implemented by the camera and available in its current state (GenICam pIsAvailable).
  bool has(std::string_view name) const;
  // The first of `names` the camera has, nullopt if none: ExposureTime vs. ExposureTimeAbs.
  std::optional<std::string> firstOf(std::initializer_list<std::string_view> names) const;

  Status setEnum(std::string_view name, std::string_view entry);
  StatusOr<std::string> getEnum(std::string_view name) const;
  std::vector<std::string> enumEntries(std::string_view name) const;  // available entries; empty if none
  bool hasEnumEntry(std::string_view name, std::string_view entry) const;

  Status setFloat(std::string_view name, double value);
  StatusOr<double> getFloat(std::string_view name) const;
  StatusOr<Bounds<double>> floatBounds(std::string_view name) const;

  Status setInt(std::string_view name, int64_t value);
  StatusOr<int64_t> getInt(std::string_view name) const;
  StatusOr<Bounds<int64_t>> intBounds(std::string_view name) const;
  int64_t intIncrement(std::string_view name) const;  // 1 when the camera does not say

  Status execute(std::string_view command);

  // Sets any feature from its text form, as a config file gives it ("Off", "1500", "true"); a Command
  // feature is executed when `value` is "execute". NotFound for a feature the camera does not have.
  Status setFromString(std::string_view name, std::string_view value);

  // One read of the GigE Vision control-channel privilege register (or the device's first register on other
  // transports): Unavailable when the camera does not answer.
  Status probe() const;

  ArvDevice* device() const { return device_; }

 private:
  ArvDevice* device_;
};

}  // namespace mvhsi::drivers::aravis
