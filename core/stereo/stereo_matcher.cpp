// SPDX-License-Identifier: Apache-2.0
// The registry of matchers by name: a fixed table, so there is no global mutable state.
#include "core/stereo/stereo_matcher.h"

#include "core/stereo/ncc_matcher.h"
#include "core/stereo/opencv_matchers.h"

namespace mvhsi::stereo {
namespace {

struct Entry {
  const char* name;
  std::unique_ptr<StereoMatcher> (*make)();
};

constexpr Entry kMatchers[] = {
    {"ncc", [] { return std::unique_ptr<StereoMatcher>(new NccMatcher()); }},
    {"opencv-bm", [] { return std::unique_ptr<StereoMatcher>(new OpenCvBmMatcher()); }},
    {"opencv-sgbm", [] { return std::unique_ptr<StereoMatcher>(new OpenCvSgbmMatcher()); }},
};

}  // namespace

StatusOr<std::unique_ptr<StereoMatcher>> makeStereoMatcher(std::string_view name) {
  for (const Entry& e : kMatchers) {
    if (name == e.name) return e.make();
  }
  std::string names;
  for (const Entry& e : kMatchers) names += fmt::format("{}{}", names.empty() ? "" : ", ", e.name);
  return absl::NotFoundError(fmt::format("stereo: no matcher named '{}'; available: {}", name, names));
}

std::vector<std::string> stereoMatcherNames() {
  std::vector<std::string> out;
  for (const Entry& e : kMatchers) out.emplace_back(e.name);
  return out;
}

}  // namespace mvhsi::stereo
