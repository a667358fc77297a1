// SPDX-License-Identifier: Apache-2.0
// Typed, documented scene parameters (`k=v` overrides on the command line and in loadScene()).
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::sim {

enum class ParamType { Number, Integer, Bool, Text };

struct ParamSpec {
  std::string name;
  ParamType type = ParamType::Number;
  std::string default_value;
  std::string doc;
  std::optional<double> min, max;
  std::vector<std::string> choices;  // Text: allowed values (empty = any)
};

std::string toString(ParamType t);

class ParamSet {
 public:
  // Adds or replaces a declaration (a scene file may redeclare a rig parameter's default).
  void declare(ParamSpec spec);
  bool has(const std::string& name) const { return specs_.count(name) != 0; }
  // Sets a value: NotFound-style InvalidArgument naming the valid parameters for an unknown name,
  // InvalidArgument for a malformed value, OutOfRange outside [min, max]. `context` starts the message.
  Status set(const std::string& name, const std::string& value, const std::string& context);
  Status setAll(const std::map<std::string, std::string>& values, const std::string& context);

  double number(const std::string& name) const;
  int integer(const std::string& name) const;
  bool flag(const std::string& name) const;
  std::string text(const std::string& name) const;
  std::string raw(const std::string& name) const;

  std::vector<ParamSpec> specs() const;
  std::map<std::string, std::string> values() const;  // every parameter, resolved

 private:
  std::map<std::string, ParamSpec> specs_;
  std::map<std::string, std::string> values_;
};

// Parses "k=v" into (k, v); InvalidArgument if there is no '=' or the key is empty.
StatusOr<std::pair<std::string, std::string>> parseAssignment(const std::string& text);

}  // namespace mvhsi::sim
