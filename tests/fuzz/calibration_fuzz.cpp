// SPDX-License-Identifier: Apache-2.0
// Calibration files (OpenCV YAML, core/calib/calibration_file.h): camera, stereo pair and rig files. Each
// input is read twice: as it is (mostly stopped by the content hash, which is the point of that check), and
// re-sealed, i.e. with any hash line replaced by the correct one, so that the fuzzer reaches the body
// readers instead of only ever producing hash mismatches.
#include <string>

#include "core/base/sha256.h"
#include "core/calib/calibration_file.h"
#include "core/calib/stereo_calibration.h"
#include "core/views/rig.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

std::string resealed(std::string text) {
  const size_t hash = text.rfind("\ncontent_sha256");
  if (hash != std::string::npos) text.resize(hash + 1);
  if (text.empty() || text.back() != '\n') text += '\n';
  return text + "content_sha256: \"" + mvhsi::sha256Hex(text) + "\"\n";
}

void readAll(const std::string& text) {
  const auto path = mvhsi::fuzz::writeScratch("calibration.yaml", text);
  (void)mvhsi::calib::readCameraCalibration(path);
  (void)mvhsi::calib::readStereoCalibration(path);
  (void)mvhsi::views::readRig(path);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(mvhsi::fuzz::asText(data, size));
  readAll(text);
  readAll(resealed(text));
  return 0;
}
