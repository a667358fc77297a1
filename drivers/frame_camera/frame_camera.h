// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <cstdint>
#include <opencv2/core.hpp>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/common/device.h"

namespace mvhsi::drivers {

enum class TriggerMode {
  Software,  // each frame is started by trigger()
  Hardware,  // each frame is started by an edge on the camera's trigger input (see drivers/trigger)
  FreeRun,   // frames follow each other at the camera's own rate (live preview)
};

// What on the trigger input starts an exposure (GenICam TriggerActivation).
enum class TriggerActivation { RisingEdge, FallingEdge, LevelHigh, LevelLow };

// How pixels travel from the camera (GenICam PixelFormat; V4L2 GREY / Y16). Frames are CV_16UC1 whatever
// the wire format.
enum class PixelFormat { Mono8, Mono12, Mono16 };

std::string_view toString(TriggerMode mode);
std::string_view toString(TriggerActivation activation);
std::string_view toString(PixelFormat format);

struct FrameSettings {
  double exposure_s = 0.1;  // seconds; paper: 0.05–1 s per wavelength
  double gain = 1.0;        // analogue gain, linear (1 = unity)
  int binning = 1;          // square binning factor: 1, 2, 4 or 8
  cv::Rect roi;             // region in unbinned sensor pixels; empty = full sensor
  int bit_depth = 16;       // significant bits per pixel (capabilities().bit_depths)
  TriggerMode trigger = TriggerMode::Software;
  // Hardware trigger: the input line ("Line0", "ccd_trigger"; empty = the camera's default), what on it
  // starts an exposure, and the delay from that edge to the start of the exposure.
  std::string trigger_line{};
  TriggerActivation trigger_activation = TriggerActivation::RisingEdge;
  double trigger_delay_s = 0.0;
};

// What a camera supports, for a client to choose settings before configure() refuses them (V4L2 has no
// software trigger; a GigE camera may lack Mono12).
struct FrameCameraCapabilities {
  std::vector<TriggerMode> trigger_modes{};
  std::vector<std::string> trigger_lines{};
  std::vector<TriggerActivation> trigger_activations{};
  std::vector<int> bit_depths{};
  std::vector<int> binning{};
  std::vector<PixelFormat> pixel_formats{};
  double min_exposure_s = 0, max_exposure_s = 0, max_gain = 1, max_trigger_delay_s = 0;
  // waitExposureEnd() tells when the sensor stops integrating (the light may change during read-out).
  bool exposure_end = false;
};

// Where a frame's timestamp comes from: the camera's own clock (start of exposure as the camera saw it) or
// the host when the frame arrived, less the exposure and read-out it must have taken.
enum class TimestampSource { Host, Device };

// The stream since startAcquisition(): what a GigE / USB3 stream reports (Aravis' ArvStream statistics).
struct StreamStatistics {
  uint64_t completed_frames = 0;
  uint64_t failed_frames = 0;  // arrived corrupt or incomplete (DataLoss)
  uint64_t lost_frames = 0;    // never delivered (buffer underrun, free-run overflow): an index gap
  uint64_t missing_packets = 0;
  uint64_t resent_packets = 0;
};

struct Frame {
  cv::Mat pixels;  // CV_16UC1, values < 2^bit_depth, size = roi / binning
  int bit_depth = 16;
  uint64_t index = 0;       // frame counter since startAcquisition(), from 0; a gap means a lost frame
  double exposure_s = 0.0;  // exposure actually used
  std::chrono::system_clock::time_point timestamp;  // start of exposure
  TimestampSource timestamp_source = TimestampSource::Host;
  double sensor_temperature_c = 0.0;
  StreamStatistics stream;  // as of this frame
};

// The spectral camera (paper: Hamamatsu C4742-80-12AG, 1344×1024, 6.45 µm pixels, 12-bit, cooled).
// Streaming: startAcquisition → (trigger → [waitExposureEnd] → waitFrame)* → stopAcquisition. snap() does one
// software frame.
// How a single frame is started on a camera with these capabilities: the software trigger, or the camera's
// own free-running stream when it has no software trigger (V4L2).
TriggerMode singleFrameTrigger(const FrameCameraCapabilities& capabilities);

class FrameCamera : public Device {
 public:
  // Valid before open(): the config's value until open() learns the camera's own, then that (cached: no
  // call to the camera).
  virtual cv::Size sensorSize() const = 0;
  // Valid before open() like sensorSize(); a real camera refines it at open().
  virtual FrameCameraCapabilities capabilities() const = 0;

  // InvalidArgument/OutOfRange for unsupported values (binning 3, exposure outside limits, ROI off sensor).
  // Only while not acquiring (FailedPrecondition otherwise). Returns the settings actually applied.
  virtual StatusOr<FrameSettings> configure(const FrameSettings& settings) = 0;
  virtual FrameSettings settings() const = 0;

  virtual Status startAcquisition(int buffer_count = 4) = 0;
  // Software trigger; FailedPrecondition unless acquiring in TriggerMode::Software.
  virtual Status trigger() = 0;
  // Returns once the oldest triggered exposure not yet returned by waitFrame() has ended: the sensor reads
  // out, and the filter or the light may change for the next frame. Unimplemented for a camera that cannot
  // tell (capabilities().exposure_end is false); FailedPrecondition without a pending exposure.
  virtual Status waitExposureEnd(std::chrono::nanoseconds timeout, std::stop_token cancel = {});
  // Next frame, or DeadlineExceeded after `timeout`, Aborted on `cancel`, DataLoss for a corrupt frame,
  // Unavailable if the camera vanished.
  virtual StatusOr<Frame> waitFrame(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) = 0;
  virtual Status stopAcquisition() = 0;

  // One frame with the current settings (acquisition is stopped again afterwards): software-triggered, or on
  // a camera without a software trigger (V4L2) the next frame of its free-running stream.
  StatusOr<Frame> snap(std::chrono::nanoseconds timeout, std::stop_token cancel = {});
};

}  // namespace mvhsi::drivers
