// SPDX-License-Identifier: Apache-2.0
// The steps of a capture (paper §2.3): the DSLR shot, each band exposed, the white and dark references, each
// taken again when it failed in a way worth retrying, written and entered in the manifest. Exposures are
// pipelined: once the sensor stops integrating, the next band is commanded while the frame reads out, and
// the sweep runs while the DSLR transfers its picture.
#include <algorithm>
#include <nlohmann/json.hpp>

#include "daemon/sequencer/capture_run.h"
#include "daemon/sequencer/sequencer.h"
#include "daemon/sequencer/step_files.h"
#include "mvhsi/version.h"

namespace mvhsi::daemon {

using drivers::DeviceState;
using Code = absl::StatusCode;

namespace {

std::chrono::nanoseconds seconds(double s) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s));
}

std::string tiffDateTime(Clock::WallTime t) {
  const std::string iso = formatUtc(t);  // 2026-12-14T17:11:20.123Z → 2026:12:14 17:11:20
  std::string d = iso.substr(0, 19);
  d[4] = ':';
  d[7] = ':';
  d[10] = ' ';
  return d;
}

// What every frame's TIFF description says about its step.
nlohmann::json stepMeta(const std::string& capture_id, const CaptureStep& step) {
  nlohmann::json meta = {{"capture_id", capture_id}, {"role", toString(step.kind)}};
  if (step.kind != StepKind::Dslr) {
    meta["band"] = step.band;
    meta["wavelength_nm"] = step.wavelength_nm;
    meta["exposure_s"] = step.exposure_s;
  }
  return meta;
}

const Status& statusOf(const Status& s) { return s; }
template <typename T>
const Status& statusOf(const StatusOr<T>& s) {
  return s.status();
}

capture::StreamRecord streamRecord(const drivers::StreamStatistics& s) {
  return {.completed_frames = s.completed_frames,
          .failed_frames = s.failed_frames,
          .lost_frames = s.lost_frames,
          .missing_packets = s.missing_packets,
          .resent_packets = s.resent_packets};
}

io::TiffTags softwareInfo() {
  io::TiffTags info;
  info.software = fmt::format("mvhsid {} ({})", kVersion, gitRevision());
  return info;
}

}  // namespace

// A failed attempt is taken again: once after reopening the devices when one vanished (Unavailable), and up
// to sequencer.frame_retries times when the frame itself timed out or arrived corrupt (r.frame_attempt: the
// failure came from the camera, not from preparing the optics).
template <typename F>
auto Sequencer::withRetries(Run& r, const CaptureStep& step, F&& attempt) -> decltype(attempt()) {
  int retries = 0;
  bool reopened = false;
  for (;;) {
    auto result = attempt();
    if (result.ok() || r.control.token().stop_requested()) return result;
    const Code code = statusOf(result).code();
    const std::string why = messageOf(statusOf(result));
    std::string message;
    if (code == Code::kUnavailable && !reopened) {
      reopened = true;
      MVHSI_RETURN_IF_ERROR(annotate(recover(r), why));
      message = fmt::format("reopened the devices after: {}", why);
    } else if (r.frame_attempt && retries < config_.frame_retries &&
               (code == Code::kDataLoss || code == Code::kDeadlineExceeded)) {
      ++retries;
      message = fmt::format("retrying after: {}", why);
    } else {
      return result;
    }
    log_->warn("capture {}: {} step {}: {}", r.plan.id, toString(step.kind), r.step_index, message);
    ProgressEvent ev;
    ev.type = ProgressEvent::Type::Retrying;
    ev.step = r.step_index;
    ev.step_kind = step.kind;
    ev.wavelength_nm = step.wavelength_nm;
    ev.exposure_s = step.exposure_s;
    ev.message = message;
    emit(r, ev);
  }
}

// How the CCD's frames are started: a pulse on sequencer.trigger_line, else the software trigger, else (a
// camera with neither, such as V4L2's) its own free-running stream.
drivers::TriggerMode Sequencer::ccdTriggerMode() const {
  if (!config_.trigger_line.empty()) return drivers::TriggerMode::Hardware;
  return drivers::singleFrameTrigger(devices_.ccd->capabilities());
}

// One CCD frame: configured, triggered (software, or a pulse on sequencer.trigger_line), and once its
// exposure is over the next band commanded while it reads out. A free-running camera's frame is the first
// whose exposure began once the band was set.
StatusOr<drivers::Frame> Sequencer::shootCcd(Run& r, size_t index) {
  const CaptureStep& step = r.plan.steps[index];
  const drivers::TriggerMode mode = ccdTriggerMode();
  const bool hardware = mode == drivers::TriggerMode::Hardware;
  drivers::FrameSettings s = devices_.ccd->settings();
  s.exposure_s = step.exposure_s;
  s.trigger = mode;
  MVHSI_RETURN_IF_ERROR(devices_.ccd->configure(s).status());
  const auto timeout = seconds(step.exposure_s + config_.frame_timeout_margin_s);
  if (mode == drivers::TriggerMode::FreeRun) return freeRunningFrame(r, index, timeout);
  MVHSI_RETURN_IF_ERROR(devices_.ccd->startAcquisition(1));
  const Clock::TimePoint start = clock_.now();
  Status st = hardware
                  ? devices_.trigger->pulse(config_.trigger_line, seconds(config_.trigger_pulse_ms / 1000))
                  : devices_.ccd->trigger();
  // A camera that cannot tell when its exposure ends (Aravis: Unimplemented) gets no overlap: the next band
  // is commanded once its frame is in.
  bool overlapped = false;
  if (st.ok()) {
    const Status end = awaitExposureEnd(r, start, step.exposure_s, timeout);
    overlapped = end.ok();
    if (!end.ok() && end.code() != Code::kUnimplemented) st = end;
  }
  if (overlapped) prepareNext(r, index + 1);
  StatusOr<drivers::Frame> frame =
      st.ok() ? devices_.ccd->waitFrame(timeout, r.control.token()) : StatusOr<drivers::Frame>(st);
  if (frame.ok() && !overlapped) prepareNext(r, index + 1);
  // Stopped after an error too, so the camera is ready for a retry; the first error wins.
  Status stop = devices_.ccd->stopAcquisition();
  if (!frame.ok()) return frame.status();
  if (!stop.ok()) return stop;
  return frame;
}

// The stream runs from here, after the band was set and settled; a frame whose exposure began earlier (one
// the driver had in flight or queued) saw the light before, so it is dropped. One whole exposure more is
// allowed for it; the next band is commanded once the frame is in.
StatusOr<drivers::Frame> Sequencer::freeRunningFrame(Run& r, size_t index, std::chrono::nanoseconds timeout) {
  const Clock::WallTime band_set = clock_.wallNow();
  const Clock::TimePoint deadline = clock_.now() + timeout + seconds(r.plan.steps[index].exposure_s);
  MVHSI_RETURN_IF_ERROR(devices_.ccd->startAcquisition());
  StatusOr<drivers::Frame> frame = absl::DeadlineExceededError("");
  int dropped = 0;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(deadline - clock_.now());
    frame = left > left.zero() ? devices_.ccd->waitFrame(left, r.control.token())
                               : StatusOr<drivers::Frame>(absl::DeadlineExceededError(fmt::format(
                                     "the free-running camera gave {} frames, each begun before the band "
                                     "was set, and no later one",
                                     dropped)));
    if (!frame.ok() || frame->timestamp >= band_set) break;
    ++dropped;
  }
  if (frame.ok()) prepareNext(r, index + 1);
  Status stop = devices_.ccd->stopAcquisition();
  if (!frame.ok()) return frame.status();
  if (!stop.ok()) return stop;
  return frame;
}

// The end of the exposure that started at `start`: the camera says when (software trigger, when it can), or
// the sequencer knows (it sent the hardware trigger pulse). A camera that cannot tell gets no overlap.
Status Sequencer::awaitExposureEnd(Run& r, Clock::TimePoint start, double exposure_s,
                                   std::chrono::nanoseconds timeout) {
  if (!config_.trigger_line.empty()) {
    const Clock::TimePoint end = start + seconds(exposure_s);
    if (end > clock_.now() && !clock_.sleepUntil(end, r.control.token()))
      return absl::AbortedError("exposure cancelled");
    return OkStatus();
  }
  if (!devices_.ccd->capabilities().exposure_end) return absl::UnimplementedError("no exposure end");
  return devices_.ccd->waitExposureEnd(timeout, r.control.token());
}

StatusOr<drivers::Frame> Sequencer::acquireFrame(Run& r, size_t index) {
  const CaptureStep& step = r.plan.steps[index];
  return withRetries(r, step, [&]() -> StatusOr<drivers::Frame> {
    r.frame_attempt = false;
    MVHSI_RETURN_IF_ERROR(prepareCcdStep(r, step));
    r.frame_attempt = true;
    return shootCcd(r, index);
  });
}

// The DSLR shot: exposed here (taken again like a frame when that fails), the first band commanded beside it;
// the camera transfers the picture during the sweep and collectStill() fetches and writes it afterwards.
Status Sequencer::exposeStill(Run& r, size_t index) {
  const CaptureStep& step = r.plan.steps[index];
  drivers::StillSettings s = devices_.dslr->settings();
  s.raw = r.plan.dslr_raw;
  MVHSI_RETURN_IF_ERROR(devices_.dslr->configure(s).status());
  return withRetries(r, step, [&]() -> Status {
    r.frame_attempt = false;
    MVHSI_RETURN_IF_ERROR(prepareDslrStep(r, step));
    r.frame_attempt = true;
    // The LCTF is in the spectral camera's path only, so the first band settles during the DSLR's exposure;
    // the OL490 lights the DSLR's picture and moves once the shutter closed.
    const bool ahead = r.plan.mode == SpectralMode::Lctf;
    if (ahead) prepareNext(r, index + 1);
    MVHSI_RETURN_IF_ERROR(devices_.dslr->expose(r.control.token()));
    if (!ahead) prepareNext(r, index + 1);
    return OkStatus();
  });
}

// The download and the TIFF writes.
StatusOr<StoredStill> Sequencer::storeStill(const std::string& id, const CaptureStep& step) {
  MVHSI_ASSIGN_OR_RETURN(drivers::StillImage img, devices_.dslr->download());
  nlohmann::json meta = stepMeta(id, step);
  meta["iso"] = img.settings.iso;
  meta["shutter_s"] = img.settings.shutter_s;
  meta["aperture_f"] = img.settings.aperture_f;
  meta["captured_at"] = formatUtc(img.captured_at);
  io::TiffTags info = softwareInfo();
  info.description = meta.dump();
  info.datetime = tiffDateTime(img.captured_at);
  StoredStill out;
  MVHSI_ASSIGN_OR_RETURN(FileEntry f, store_.writeTiff(id, step.file, img.rgb, "dslr", info));
  DslrEntry& d = out.entry;
  d.file = step.file;
  d.iso = img.settings.iso;
  d.shutter_s = img.settings.shutter_s;
  d.aperture_f = img.settings.aperture_f;
  d.bit_depth = img.bit_depth;
  d.width = img.rgb.cols;
  d.height = img.rgb.rows;
  d.captured_at = formatUtc(img.captured_at);
  out.files.push_back(f);
  if (img.raw) {
    const std::string raw_file = "dslr/multiview_raw.tiff";
    info.significant_bits = 12;
    MVHSI_ASSIGN_OR_RETURN(FileEntry fr, store_.writeTiff(id, raw_file, *img.raw, "dslr_raw", info));
    d.raw_file = raw_file;
    d.bayer_pattern = img.bayer_pattern;
    out.files.push_back(fr);
  }
  out.rgb = img.rgb;
  return out;
}

Status Sequencer::runStep(Run& r, size_t index) {
  return r.plan.steps[index].kind == StepKind::Dslr ? runDslrStep(r, index) : runCcdStep(r, index);
}

Status Sequencer::runDslrStep(Run& r, size_t index) {
  MVHSI_RETURN_IF_ERROR(exposeStill(r, index));
  r.still_step = index;
  r.still = std::make_unique<StillCollector>(
      clock_, devices_.dslr->pictureReadyAt(),
      [this, id = r.plan.id, step = r.plan.steps[index]] { return storeStill(id, step); });
  return OkStatus();
}

// The DSLR step ends when its picture is written (beside the sweep, StillCollector). A download that failed
// in a way worth retrying is shot again here (scene and lights restored first) when `reshoot`.
Status Sequencer::collectStill(Run& r, bool reshoot) {
  if (!r.still_step) return OkStatus();
  const size_t index = *r.still_step;
  const CaptureStep& step = r.plan.steps[index];
  r.still_step.reset();
  StatusOr<StoredStill> stored = r.still ? r.still->take() : storeStill(r.plan.id, step);
  r.still.reset();
  const Code code = stored.status().code();
  if (!stored.ok() && reshoot && !r.control.token().stop_requested() &&
      (code == Code::kDataLoss || code == Code::kDeadlineExceeded || code == Code::kUnavailable)) {
    const std::string message = fmt::format("shooting again after: {}", messageOf(stored.status()));
    log_->warn("capture {}: dslr step {}: {}", r.plan.id, index, message);
    ProgressEvent ev;
    ev.type = ProgressEvent::Type::Retrying;
    ev.step = int(index);
    ev.step_kind = step.kind;
    ev.message = message;
    emit(r, ev);
    if (r.target != drivers::Target::Scene)
      MVHSI_RETURN_IF_ERROR(placeTarget(r, step, drivers::Target::Scene));
    if (code == Code::kUnavailable) MVHSI_RETURN_IF_ERROR(reopen(devices_.dslr));
    r.lights_off = false;
    MVHSI_RETURN_IF_ERROR(setUpLights(r));
    MVHSI_RETURN_IF_ERROR(exposeStill(r, index));
    r.commanded_nm.reset();  // prepareNext moved it ahead for a step that is done
    stored = storeStill(r.plan.id, step);
  }
  MVHSI_RETURN_IF_ERROR(annotate(stored.status(), fmt::format("step {} (dslr)", index)));
  if (frame_observer_) frame_observer_(r.plan.id, step, stored->rgb);
  for (FileEntry& f : stored->files) r.manifest.files.push_back(std::move(f));
  r.manifest.dslr = std::move(stored->entry);
  return stepFinished(r, index);
}

Status Sequencer::runCcdStep(Run& r, size_t index) {
  const CaptureStep& step = r.plan.steps[index];
  const std::string& id = r.plan.id;
  MVHSI_ASSIGN_OR_RETURN(drivers::Frame frame, acquireFrame(r, index));
  if (frame_observer_) frame_observer_(id, step, frame.pixels);
  nlohmann::json meta = stepMeta(id, step);
  meta["captured_at"] = formatUtc(frame.timestamp);
  meta["bit_depth"] = frame.bit_depth;
  meta["frame_index"] = frame.index;
  io::TiffTags info = softwareInfo();
  info.description = meta.dump();
  info.datetime = tiffDateTime(frame.timestamp);
  info.significant_bits = frame.bit_depth;
  const drivers::FrameSettings settings = devices_.ccd->settings();
  FrameRecord record{.frame = frame, .gain = settings.gain, .binning = settings.binning};
  record.frame.pixels = cv::Mat();
  if (!r.writer) r.writer = std::make_unique<FrameWriter>(store_, id);
  MVHSI_RETURN_IF_ERROR(r.writer->status());  // a frame could not be written: stop here
  r.writer->submit({.file = step.file,
                    .role = std::string(toString(step.kind)),
                    .pixels = std::move(frame.pixels),
                    .tags = info,
                    .done = [this, &r, index, record = std::move(record)](StatusOr<FileEntry> entry) {
                      return frameWritten(r, index, record, std::move(entry));
                    }});
  return OkStatus();
}

// On the frame writer's thread, once step `index`'s frame is on disk (or could not be written): it enters the
// manifest and its step finishes.
Status Sequencer::frameWritten(Run& r, size_t index, const FrameRecord& record, StatusOr<FileEntry> entry) {
  const CaptureStep& step = r.plan.steps[index];
  MVHSI_RETURN_IF_ERROR(annotate(entry.status(), fmt::format("step {} ({} {} nm)", index, toString(step.kind),
                                                             nmLabel(step.wavelength_nm))));
  r.manifest.files.push_back(std::move(*entry));
  recordFrame(r, step, record);
  return stepFinished(r, index);
}

// The frame's entry in its band of the manifest: the band itself, its white or its dark.
void Sequencer::recordFrame(Run& r, const CaptureStep& step, const FrameRecord& record) {
  BandEntry& b = r.manifest.bands[size_t(step.band)];
  const drivers::Frame& frame = record.frame;
  const bool reference_capture = b.file.empty();  // a white without a band: record the camera with it
  if (step.kind == StepKind::Band || (step.kind == StepKind::White && reference_capture)) {
    b.gain = record.gain;
    b.binning = record.binning;
    b.bit_depth = frame.bit_depth;
    b.captured_at = formatUtc(frame.timestamp);
    b.sensor_temperature_c = frame.sensor_temperature_c;
  }
  if (step.kind == StepKind::Band) {
    b.file = step.file;
    b.exposure_s = frame.exposure_s;
    b.stream = streamRecord(frame.stream);
  } else if (step.kind == StepKind::White) {
    b.white = step.file;
    b.white_exposure_s = frame.exposure_s;
    b.white_gain = record.gain;
    b.white_stream = streamRecord(frame.stream);
  } else {
    b.dark = step.file;
    b.dark_exposure_s = frame.exposure_s;
    b.dark_gain = record.gain;
    b.dark_stream = streamRecord(frame.stream);
  }
}

}  // namespace mvhsi::daemon
