// SPDX-License-Identifier: Apache-2.0
// Suspenders (after Bluesky's): conditions checked at every safe point of a run that suspend it while they
// hold, each with its own clear condition (hysteresis), so the run resumes by itself once it is safe again.
//   device_lost   a device the stage needs is gone (checked by reopening it; back once it opens again)
//   ambient_light the mean of a dark probe frame (every light off) is above trip_dn; clears below resume_dn
//   motion        the shift between consecutive probe frames of the subject exceeds trip_px; clears after
//                 settle_count probes in a row below resume_px
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <stop_token>
#include <string>

#include "daemon/protocol/protocol.h"
#include "daemon/protocol/run_rig.h"

namespace mvhsi::daemon::protocol {

class Suspender {
 public:
  virtual ~Suspender() = default;
  virtual SuspenderKind kind() const = 0;
  // At a safe point: why it trips now, or nullopt. An error: the probe itself failed.
  virtual StatusOr<std::optional<std::string>> check(const Stage& stage, std::stop_token cancel) = 0;
  // While suspended: whether the condition cleared; *detail says what was measured.
  virtual StatusOr<bool> cleared(const Stage& stage, std::stop_token cancel, std::string* detail) = 0;
  virtual double checkIntervalS() const = 0;
  // A new stage starts (references taken in another stage do not carry over).
  virtual void reset() {}
};

std::unique_ptr<Suspender> makeSuspender(SuspenderKind kind, const SuspenderSettings& settings, RunRig& rig);

// Translation between two frames of the same scene, in pixels of `a` (phase correlation on a copy at most
// 256 px wide, Hanning-windowed): the motion measure.
double frameShiftPx(const cv::Mat& a, const cv::Mat& b);

}  // namespace mvhsi::daemon::protocol
