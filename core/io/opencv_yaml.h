// SPDX-License-Identifier: Apache-2.0
// The checks a text must pass before OpenCV's FileStorage parses it. OpenCV 4.6's YAML and XML parsers crash
// or never return on some damaged input (each found by fuzzing: tests/fuzz/corpus/*/regress-*), and a
// calibration or registration file comes from disk, where it may be truncated, edited or hostile.
#pragma once

#include <string>
#include <string_view>

#include "core/base/status.h"

namespace mvhsi::io {

// OK when `text` is safe to hand to `cv::FileStorage` in YAML form: text without NUL bytes, not XML, valid
// YAML (checked with yaml-cpp, which reports errors instead of looping), its top-level keys in column 0 as
// OpenCV writes them. `where` names the file in errors, `what` its kind ("calibration", "registration").
Status checkOpenCvYamlText(const std::string& text, std::string_view where, std::string_view what);

}  // namespace mvhsi::io
