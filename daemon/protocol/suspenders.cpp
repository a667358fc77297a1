// SPDX-License-Identifier: Apache-2.0
#include "daemon/protocol/suspenders.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace mvhsi::daemon::protocol {

namespace {

std::string lostText(const std::vector<LostDevice>& lost) {
  std::string s;
  for (const auto& d : lost) s += (s.empty() ? "" : "; ") + d.error;
  return s;
}

class DeviceLostSuspender final : public Suspender {
 public:
  DeviceLostSuspender(const DeviceLostSettings& s, RunRig& rig) : settings_(s), rig_(rig) {}
  SuspenderKind kind() const override { return SuspenderKind::DeviceLost; }
  double checkIntervalS() const override { return settings_.check_interval_s; }

  StatusOr<std::optional<std::string>> check(const Stage& stage, std::stop_token) override {
    const auto lost = rig_.lostDevices(stage.capture);
    if (lost.empty()) return std::optional<std::string>();
    return std::optional<std::string>("device lost: " + lostText(lost));
  }
  StatusOr<bool> cleared(const Stage& stage, std::stop_token, std::string* detail) override {
    const auto lost = rig_.lostDevices(stage.capture);
    *detail = lost.empty() ? "every device the stage needs answers again" : lostText(lost);
    return lost.empty();
  }

 private:
  DeviceLostSettings settings_;
  RunRig& rig_;
};

class AmbientLightSuspender final : public Suspender {
 public:
  AmbientLightSuspender(const AmbientLightSettings& s, RunRig& rig) : settings_(s), rig_(rig) {}
  SuspenderKind kind() const override { return SuspenderKind::AmbientLight; }
  double checkIntervalS() const override { return settings_.check_interval_s; }

  StatusOr<std::optional<std::string>> check(const Stage&, std::stop_token cancel) override {
    MVHSI_ASSIGN_OR_RETURN(double dn, rig_.darkLevel(settings_.exposure_s, cancel));
    if (dn <= settings_.trip_dn) return std::optional<std::string>();
    return std::optional<std::string>(
        fmt::format("ambient light: a dark frame ({} s, every light off) reads {:.1f} DN, above {:.1f} DN",
                    settings_.exposure_s, dn, settings_.trip_dn));
  }
  StatusOr<bool> cleared(const Stage&, std::stop_token cancel, std::string* detail) override {
    MVHSI_ASSIGN_OR_RETURN(double dn, rig_.darkLevel(settings_.exposure_s, cancel));
    *detail = fmt::format("dark frame {:.1f} DN (resumes below {:.1f} DN)", dn, settings_.resume_dn);
    return dn < settings_.resume_dn;
  }

 private:
  AmbientLightSettings settings_;
  RunRig& rig_;
};

class MotionSuspender final : public Suspender {
 public:
  MotionSuspender(const MotionSettings& s, RunRig& rig) : settings_(s), rig_(rig) {}
  SuspenderKind kind() const override { return SuspenderKind::Motion; }
  double checkIntervalS() const override { return settings_.check_interval_s; }
  void reset() override { previous_.release(); }

  StatusOr<std::optional<std::string>> check(const Stage& stage, std::stop_token cancel) override {
    MVHSI_ASSIGN_OR_RETURN(cv::Mat frame, probe(stage, cancel));
    std::optional<std::string> why;
    if (!previous_.empty() && previous_.size() == frame.size()) {
      const double shift = frameShiftPx(previous_, frame);
      if (shift > settings_.trip_px)
        why = fmt::format(
            "subject motion: the subject moved {:.1f} px between probe frames (more than {:.1f} px)", shift,
            settings_.trip_px);
    }
    previous_ = frame;
    still_ = 0;
    return why;
  }
  StatusOr<bool> cleared(const Stage& stage, std::stop_token cancel, std::string* detail) override {
    MVHSI_ASSIGN_OR_RETURN(cv::Mat frame, probe(stage, cancel));
    const double shift = previous_.size() == frame.size() ? frameShiftPx(previous_, frame) : 1e9;
    previous_ = frame;
    still_ = shift < settings_.resume_px ? still_ + 1 : 0;
    *detail = fmt::format("moved {:.1f} px since the last probe; still for {} of {} probes", shift, still_,
                          settings_.settle_count);
    return still_ >= settings_.settle_count;
  }

 private:
  StatusOr<cv::Mat> probe(const Stage& stage, std::stop_token cancel) {
    const CaptureSpec& c = stage.capture;
    const double nm = settings_.wavelength_nm > 0 ? settings_.wavelength_nm
                      : c.wavelengths_nm.empty()  ? 0.0
                                                  : c.wavelengths_nm.front();
    const double exposure = settings_.exposure_s > 0 ? settings_.exposure_s
                            : c.exposures_s.empty()  ? 0.0
                                                     : c.exposures_s.front();
    return rig_.probeFrame(c, nm, exposure, cancel);
  }

  MotionSettings settings_;
  RunRig& rig_;
  cv::Mat previous_;
  int still_ = 0;
};

}  // namespace

std::unique_ptr<Suspender> makeSuspender(SuspenderKind kind, const SuspenderSettings& settings, RunRig& rig) {
  switch (kind) {
    case SuspenderKind::DeviceLost:
      return std::make_unique<DeviceLostSuspender>(settings.device_lost, rig);
    case SuspenderKind::AmbientLight:
      return std::make_unique<AmbientLightSuspender>(settings.ambient_light, rig);
    case SuspenderKind::Motion:
      return std::make_unique<MotionSuspender>(settings.motion, rig);
  }
  return nullptr;
}

double frameShiftPx(const cv::Mat& a, const cv::Mat& b) {
  const double scale = a.cols > 256 ? 256.0 / a.cols : 1.0;
  auto prepare = [&](const cv::Mat& m) {
    cv::Mat f;
    m.convertTo(f, CV_64F);
    if (scale < 1) cv::resize(f, f, cv::Size(), scale, scale, cv::INTER_AREA);
    return f;
  };
  const cv::Mat fa = prepare(a), fb = prepare(b);
  cv::Mat window;
  cv::createHanningWindow(window, fa.size(), CV_64F);
  const cv::Point2d shift = cv::phaseCorrelate(fa, fb, window);
  return std::hypot(shift.x, shift.y) / scale;
}

}  // namespace mvhsi::daemon::protocol
