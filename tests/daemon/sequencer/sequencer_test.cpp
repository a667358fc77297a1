// SPDX-License-Identifier: Apache-2.0
// The capture sequencer on the simulated rig, on a VirtualClock: device call order, settle/exposure timing,
// both spectral modes, references, abort, SIGTERM-style stop, vanishing devices, full disk, crash + recovery.
#include "daemon/sequencer/sequencer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "daemon/storage/reconcile.h"
#include "drivers/frame_camera/v4l2_frame_camera.h"
#include "drivers/rig/rig.h"
#include "drivers/simulation/synthetic_renderer.h"
#include "drivers/transport/v4l2_device_fake.h"
#include "tests/daemon/sequencer/recording_devices.h"
#include "tests/daemon/temp_dir.h"

namespace mvhsi::daemon {
namespace {

using ::testing::Contains;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

// Small frames, same code paths: the CCD marker has 400 nm / 336 px = 1.19 nm per column, decoded to ±2
// columns.
constexpr double kMarkerTolNm = 2 * 400.0 / 336;

constexpr const char* kRig = R"(
rig: {name: test-rig}
simulation: {renderer: synthetic, seed: 5}
devices:
  dslr: {backend: sim, width: 429, height: 285}
  ccd: {backend: sim, width: 336, height: 256}
  lctf: {backend: sim}
  lamp: {backend: sim}
  ol490: {backend: sim}
  trigger: {backend: sim}
)";

std::shared_ptr<spdlog::logger> quietLogger() {
  return std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>());
}

class SequencerTest : public testing::TempDirTest {
 public:
  // The CCD vanishes on its third frame (the third band) and, reopened, again on every frame after.
  void armCameraDisconnectAfterTwoFrames() {
    ASSERT_TRUE(rig_->ccd()->properties().set("sim_fault_after", int64_t{2}).ok());
    ASSERT_TRUE(rig_->ccd()->properties().set("sim_fault_repeat", true).ok());
    ASSERT_TRUE(rig_->ccd()->properties().set("sim_fault", std::string("disconnect")).ok());
  }
  // The data volume fills up on the fourth TIFF.
  void armDiskFullAfterThreeFiles() {
    hooks_.before_write = [this](const fs::path& p, uint64_t) -> Status {
      if (p.extension() == ".tiff" && ++tiffs_written_ > 3)
        return absl::ResourceExhaustedError(
            fmt::format("{}: No space left on device (free disk space on the data volume)", p.string()));
      return OkStatus();
    };
    makeSequencer();
  }

 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    auto root = drivers::parseYaml(kRig, "test-rig.yaml");
    ASSERT_TRUE(root.ok());
    drivers::RigOptions o;
    o.clock = &clock_;
    auto rig = drivers::buildRig(*root, "test-rig.yaml", ".", o);
    ASSERT_TRUE(rig.ok()) << rig.status();
    rig_ = std::move(*rig);
    ASSERT_TRUE(rig_->openAll().ok());
    log_ = std::make_unique<testing::CallLog>(clock_);
    lctf_ = std::make_unique<testing::RecordingFilter>(rig_->lctf(), *log_);
    lamp_ = std::make_unique<testing::RecordingLight>(rig_->lamp(), "lamp", *log_);
    ol490_ = std::make_unique<testing::RecordingLight>(rig_->ol490(), "ol490", *log_);
    ccd_ = std::make_unique<testing::RecordingCamera>(rig_->ccd(), *log_);
    dslr_ = std::make_unique<testing::RecordingStill>(rig_->dslr(), *log_);
    target_ = std::make_unique<testing::RecordingTarget>(rig_->whiteTarget(), *log_);
    makeSequencer();
  }

  RigDevices devices() {
    RigDevices d;
    d.dslr = dslr_.get();
    d.ccd = ccd_.get();
    d.lctf = lctf_.get();
    d.lamp = lamp_.get();
    d.ol490 = ol490_.get();
    d.trigger = rig_->trigger();
    d.white_target = target_.get();
    auto* world = rig_->world();
    d.scene = [world] {
      return std::optional(std::make_pair(world->renderer().sceneName(), world->sceneTimeS()));
    };
    d.rig_name = rig_->name();
    d.config_sha256 = rig_->configSha256();
    return d;
  }
  void makeSequencer() {
    store_ = std::make_unique<CaptureStore>(dir_, hooks_);
    ASSERT_TRUE(store_->init().ok());
    auto c = Catalogue::open(store_->cataloguePath());
    ASSERT_TRUE(c.ok());
    catalogue_ = std::move(*c);
    sequencer_ =
        std::make_unique<Sequencer>(devices(), *store_, catalogue_.get(), config_, 0, clock_, quietLogger());
  }

  CaptureResult capture(const CaptureRequest& req, std::function<void(const ProgressEvent&)> on_event = {}) {
    auto plan = sequencer_->plan(req);
    EXPECT_TRUE(plan.ok()) << plan.status();
    if (!plan.ok()) return {};
    return sequencer_->run(*plan, control_, [&](const ProgressEvent& ev) {
      events_.push_back(ev);
      if (on_event) on_event(ev);
    });
  }
  Status planError(const CaptureRequest& req) { return sequencer_->plan(req).status(); }

  fs::path file(const CaptureResult& r, const std::string& rel) { return store_->captureDir(r.id) / rel; }
  double marker(const CaptureResult& r, const std::string& rel) {
    auto img = io::readTiff(file(r, rel));
    EXPECT_TRUE(img.ok()) << img.status();
    return img.ok() ? drivers::simulation::SyntheticRenderer::markerWavelengthNm(*img) : 0;
  }
  // Every file the manifest lists exists with its checksum, and nothing else (besides the manifest) is on
  // disk.
  void expectFilesMatchManifest(const CaptureResult& r) {
    auto m = store_->readManifest(r.id);
    ASSERT_TRUE(m.ok());
    std::set<std::string> listed;
    for (const auto& f : m->files) {
      listed.insert(f.path);
      EXPECT_EQ(*sha256File(file(r, f.path)), f.sha256) << f.path;
    }
    for (auto& e : fs::recursive_directory_iterator(store_->captureDir(r.id))) {
      if (!e.is_regular_file()) continue;
      const std::string rel = fs::relative(e.path(), store_->captureDir(r.id)).string();
      if (rel != "manifest.json") {
        EXPECT_TRUE(listed.count(rel)) << "unlisted file " << rel;
      }
    }
  }

  VirtualClock clock_;
  std::unique_ptr<drivers::Rig> rig_;
  std::unique_ptr<testing::CallLog> log_;
  std::unique_ptr<testing::RecordingFilter> lctf_;
  std::unique_ptr<testing::RecordingLight> lamp_, ol490_;
  std::unique_ptr<testing::RecordingCamera> ccd_;
  std::unique_ptr<testing::RecordingStill> dslr_;
  std::unique_ptr<testing::RecordingTarget> target_;
  StorageHooks hooks_;
  SequencerConfig config_;
  std::unique_ptr<CaptureStore> store_;
  std::unique_ptr<Catalogue> catalogue_;
  std::unique_ptr<Sequencer> sequencer_;
  CaptureControl control_;
  std::vector<ProgressEvent> events_;
  int tiffs_written_ = 0;
};

TEST_F(SequencerTest, LctfCaptureCallsDevicesInOrderAndEveryFrameLandsInItsFile) {
  CaptureRequest req;
  req.wavelengths_nm = {520, 560, 600};
  req.exposures_s = {0.1, 0.2, 0.3};
  req.subject_id = "P-0042";
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  EXPECT_THAT(
      log_->names({"lamp.setOutput", "ol490.setOutput", "dslr.", "lctf.", "ccd.configure", "ccd.trigger"}),
      // The first band is commanded beside the DSLR shot (the LCTF is not in the DSLR's path).
      ElementsAre("ol490.setOutput(off)", "lamp.setOutput(on)", "lctf.setWavelength(520)", "dslr.capture",
                  "lctf.waitSettled", "ccd.configure(0.1)", "ccd.trigger", "lctf.setWavelength(560)",
                  "lctf.waitSettled", "ccd.configure(0.2)", "ccd.trigger", "lctf.setWavelength(600)",
                  "lctf.waitSettled", "ccd.configure(0.3)", "ccd.trigger",
                  "lamp.setOutput(off)"));  // restored: the lamp was off before the capture
  ASSERT_EQ(r.manifest.bands.size(), 3u);
  for (const BandEntry& b : r.manifest.bands) {
    EXPECT_NEAR(marker(r, b.file), b.wavelength_nm, kMarkerTolNm) << b.file;
    EXPECT_DOUBLE_EQ(b.fwhm_nm, 7.0);
  }
  EXPECT_EQ(r.manifest.bands[1].file, "spectral/band_01_560nm.tiff");
  EXPECT_DOUBLE_EQ(r.manifest.bands[2].exposure_s, 0.3);
  EXPECT_EQ(r.manifest.bands[0].bit_depth, 12);
  ASSERT_TRUE(r.manifest.dslr.has_value());
  EXPECT_EQ(r.manifest.dslr->width, 429);
  EXPECT_EQ(r.manifest.files.size(), 4u);
  EXPECT_EQ(r.manifest.subject_id, "P-0042");
  EXPECT_EQ(r.manifest.devices.count("ccd"), 1u);
  EXPECT_EQ(r.manifest.devices.count("ol490"), 0u);  // not used in lctf mode
  expectFilesMatchManifest(r);
  auto row = catalogue_->get(r.id);
  EXPECT_EQ((*row)->state, CaptureState::Complete);
  EXPECT_EQ((*row)->subject_id, "P-0042");
}

// The sweep is pipelined: a band is commanded once the previous exposure is over (never during one), it
// settles (5 ms command + 50 ms) while the previous frame reads out (110 ms), so each exposure starts the
// moment the previous frame is in: exposure + read-out per band, the physical floor.
TEST_F(SequencerTest, EachBandSettlesDuringThePreviousReadoutAndNeverMovesDuringAnExposure) {
  CaptureRequest req;
  req.wavelengths_nm = {520, 560, 600};
  req.exposures_s = {0.1, 0.25, 0.2};
  ASSERT_EQ(capture(req).state, CaptureState::Complete);
  const auto calls = log_->calls();
  auto all = [&](const std::string& prefix) {
    std::vector<testing::Call> out;
    for (const auto& c : calls)
      if (c.what.rfind(prefix, 0) == 0) out.push_back(c);
    return out;
  };
  const auto tunes = all("lctf.setWavelength"), triggers = all("ccd.trigger"),
             ends = all("ccd.waitExposureEnd"), frames = all("ccd.waitFrame");
  ASSERT_EQ(tunes.size(), 3u);
  ASSERT_EQ(triggers.size(), 3u);
  ASSERT_EQ(ends.size(), 3u);
  ASSERT_EQ(frames.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_GE(triggers[k].start_ms, tunes[k].start_ms + 55.0) << k;  // settled before the exposure
    EXPECT_DOUBLE_EQ(ends[k].end_ms - triggers[k].start_ms, req.exposures_s[k] * 1000) << k;
    // Exposure + 110 ms full-frame readout.
    EXPECT_DOUBLE_EQ(frames[k].end_ms - triggers[k].start_ms, req.exposures_s[k] * 1000 + 110.0) << k;
    if (k == 0) continue;
    EXPECT_GE(tunes[k].start_ms, ends[k - 1].end_ms) << k;              // not during exposure k-1
    EXPECT_DOUBLE_EQ(triggers[k].start_ms, frames[k - 1].end_ms) << k;  // nothing left to wait for
  }
  // The lamp warmed up (300 ms) before the DSLR shot.
  const auto on = all("lamp.waitSettled"), shot = all("dslr.capture");
  ASSERT_FALSE(on.empty());
  ASSERT_FALSE(shot.empty());
  EXPECT_GE(shot[0].start_ms, on[0].end_ms);
  EXPECT_DOUBLE_EQ(on[0].end_ms - on[0].start_ms, 300.0);
  // The LCTF is not in the DSLR's path: the first band settles during the shot, and the sweep starts when
  // the shutter closes (the picture is fetched after the sweep).
  EXPECT_LE(tunes[0].end_ms, shot[0].start_ms);
  EXPECT_DOUBLE_EQ(triggers[0].start_ms, shot[0].end_ms);
}

// A camera without a software trigger (V4L2) serves the capture from its own stream: each band's frame is the
// first whose exposure began once the band was set and settled (the frame the driver had in flight is
// dropped), and the next band is commanded only once that frame is in.
TEST_F(SequencerTest, ACameraWithoutASoftwareTriggerServesTheCaptureFromItsStream) {
  ccd_->free_run_only = true;
  CaptureRequest req;
  req.wavelengths_nm = {520, 560, 600};
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  EXPECT_THAT(log_->names({"lctf.setWavelength", "ccd.waitFrame", "ccd.trigger"}),
              ElementsAre("lctf.setWavelength(520)", "ccd.waitFrame", "ccd.waitFrame",
                          "lctf.setWavelength(560)", "ccd.waitFrame", "ccd.waitFrame",
                          "lctf.setWavelength(600)", "ccd.waitFrame", "ccd.waitFrame"));
  ASSERT_EQ(r.manifest.bands.size(), 3u);
  ASSERT_EQ(ccd_->frames_returned.size(), 6u);  // per band: the frame begun before, then the band's
  for (size_t k = 0; k < 3; ++k) {
    const BandEntry& b = r.manifest.bands[k];
    EXPECT_NEAR(marker(r, b.file), b.wavelength_nm, kMarkerTolNm) << b.file;
    auto written = io::readTiff(file(r, b.file));
    ASSERT_TRUE(written.ok()) << written.status();
    EXPECT_EQ(cv::norm(*written, ccd_->frames_returned[2 * k + 1], cv::NORM_INF), 0.0)
        << b.file << " is not the frame begun after its band was set";
    EXPECT_GT(cv::norm(*written, ccd_->frames_returned[2 * k], cv::NORM_INF), 0.0) << b.file;
  }
  expectFilesMatchManifest(r);
}

// The V4L2 backend itself, on an in-process node, serves a capture: every band is a frame of its stream
// (the node's test pattern), at the size and depth the node gives.
class SequencerV4l2Test : public SequencerTest {
 protected:
  void SetUp() override {
    SequencerTest::SetUp();
    drivers::V4l2FrameCameraConfig c;
    c.path = drivers::transport::FakeV4l2Config{}.path;
    c.opener = node_.opener();
    v4l2_ = std::make_unique<drivers::V4l2FrameCamera>(std::move(c), clock_);
    ASSERT_TRUE(v4l2_->open().ok());
    ccd_ = std::make_unique<testing::RecordingCamera>(v4l2_.get(), *log_);
    makeSequencer();
  }
  drivers::transport::FakeV4l2Camera node_{{}, clock_};
  std::unique_ptr<drivers::V4l2FrameCamera> v4l2_;
};

TEST_F(SequencerV4l2Test, AV4l2CameraServesACaptureThroughItsRealBackend) {
  CaptureRequest req;
  req.wavelengths_nm = {520, 600};
  req.exposures_s = {0.05, 0.1};
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  ASSERT_EQ(r.manifest.bands.size(), 2u);
  for (const BandEntry& b : r.manifest.bands) {
    auto img = io::readTiff(file(r, b.file));
    ASSERT_TRUE(img.ok()) << img.status();
    ASSERT_EQ(img->size(), cv::Size(1280, 1024)) << b.file;
    const uint32_t sequence = img->at<uint16_t>(0, 0);  // the pattern is (x + y + sequence)
    for (const cv::Point p : {cv::Point(5, 7), cv::Point(1279, 1023), cv::Point(640, 3)})
      EXPECT_EQ(img->at<uint16_t>(p), drivers::transport::fakeV4l2Pixel(V4L2_PIX_FMT_Y16, p.x, p.y, sequence))
          << b.file << " at " << p;
    EXPECT_DOUBLE_EQ(b.exposure_s, b.wavelength_nm == 520 ? 0.05 : 0.1);
  }
  EXPECT_EQ(node_.control(V4L2_CID_EXPOSURE_ABSOLUTE), 1000);  // the last band's 0.1 s in 100 µs units
  expectFilesMatchManifest(r);
}

// The calendar clock is set back an hour and then forward a day in the middle of a capture (an operator, or
// NTP stepping the clock): every wait runs on monotonic time, so the capture takes exactly as long as one
// without the jumps, no frame times out, and nothing is retried. Set back again before the next capture, the
// new capture's id still sorts after the previous ones, so the catalogue lists it first.
TEST_F(SequencerTest, ACalendarClockJumpBreaksNeitherTimingNorTheCatalogueOrder) {
  using std::chrono::hours;
  CaptureRequest req;
  req.wavelengths_nm = {520, 560, 600};
  const auto t0 = clock_.elapsed();
  const CaptureResult plain = capture(req);
  ASSERT_EQ(plain.state, CaptureState::Complete) << plain.error;
  const auto plain_took = clock_.elapsed() - t0;

  events_.clear();
  const auto t1 = clock_.elapsed();
  const CaptureResult jumped = capture(req, [&](const ProgressEvent& e) {
    if (e.type == ProgressEvent::Type::StepStarted && e.step == 1) clock_.jumpWall(-hours(1));
    if (e.type == ProgressEvent::Type::StepStarted && e.step == 2) clock_.jumpWall(hours(24));
  });
  ASSERT_EQ(jumped.state, CaptureState::Complete) << jumped.error;
  EXPECT_EQ(clock_.elapsed() - t1, plain_took);
  for (const auto& e : events_) EXPECT_NE(e.type, ProgressEvent::Type::Retrying) << e.message;
  expectFilesMatchManifest(jumped);

  clock_.jumpWall(-hours(48));  // now a day before the first capture
  const CaptureResult back = capture(req);
  ASSERT_EQ(back.state, CaptureState::Complete) << back.error;
  EXPECT_LT(plain.id, jumped.id);
  EXPECT_LT(jumped.id, back.id);
  EXPECT_LT(back.manifest.started_at, plain.manifest.started_at);  // the clock's own reading is kept
  auto rows = catalogue_->list();
  ASSERT_TRUE(rows.ok());
  ASSERT_EQ(rows->size(), 3u);
  EXPECT_EQ((*rows)[0].id, back.id);  // newest first
  EXPECT_EQ((*rows)[2].id, plain.id);
}

TEST_F(SequencerTest, Ol490ModeSetsBandsWithTheFilterOutOfThePath) {
  CaptureRequest req;
  req.mode = SpectralMode::Ol490;
  req.wavelengths_nm = {450, 540, 660};
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  const auto names = log_->names({"ol490.", "lctf.", "lamp."});
  EXPECT_THAT(names, Contains("ol490.setBand(450,2)"));
  EXPECT_THAT(names, Contains("ol490.setBand(660,2)"));
  for (const auto& n : names) EXPECT_EQ(n.rfind("lctf.", 0), std::string::npos) << n;
  EXPECT_FALSE(rig_->world()->filterMounted());
  for (const BandEntry& b : r.manifest.bands) {
    EXPECT_NEAR(marker(r, b.file), b.wavelength_nm, kMarkerTolNm) << b.file;
    EXPECT_DOUBLE_EQ(b.fwhm_nm, 2.0);
  }
  EXPECT_EQ(r.manifest.mode, SpectralMode::Ol490);
  EXPECT_EQ(r.manifest.devices.count("lctf"), 0u);
  expectFilesMatchManifest(r);
}

TEST_F(SequencerTest, WhiteAndDarkFramesInTheSameCapture) {
  CaptureRequest req;
  req.wavelengths_nm = {540, 580};
  req.exposures_s = {0.2};
  req.white = req.dark = true;
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  EXPECT_EQ(r.manifest.files.size(), 1u + 2 + 2 + 2);
  const auto names = log_->names({"target", "lamp.setOutput", "ccd.configure"});
  // Whites with the tile under the tube at 1/4 of the exposure; darks with the light off at the full
  // exposure.
  EXPECT_THAT(names,
              ElementsAre("lamp.setOutput(on)", "ccd.configure(0.2)", "ccd.configure(0.2)", "target(white)",
                          "ccd.configure(0.05)", "ccd.configure(0.05)", "lamp.setOutput(off)",
                          "ccd.configure(0.2)", "ccd.configure(0.2)", "target(scene)"));
  EXPECT_FALSE(*rig_->lamp()->outputOn());  // off before the capture, off after the darks: nothing to restore
  const BandEntry& b = r.manifest.bands[0];
  EXPECT_EQ(b.white, "reference/white_00_540nm.tiff");
  EXPECT_DOUBLE_EQ(b.white_exposure_s, 0.05);
  EXPECT_EQ(b.dark, "reference/dark_00_540nm.tiff");
  EXPECT_DOUBLE_EQ(b.dark_exposure_s, 0.2);
  auto white = io::readTiff(file(r, b.white));
  auto dark = io::readTiff(file(r, b.dark));
  auto band = io::readTiff(file(r, b.file));
  ASSERT_TRUE(white.ok() && dark.ok() && band.ok());
  using drivers::simulation::SyntheticRenderer;
  // Dark: only the bias and 0.2 s of dark current (read noise averages out over 86 kpx).
  EXPECT_NEAR(cv::mean(*dark)[0], SyntheticRenderer::kOffsetDn12 + SyntheticRenderer::kDarkDnPerS12 * 0.2,
              0.5);
  // White at 1/4 of the exposure on a 0.99 tile vs. the scene's mean 0.45 (+ marker): 0.99/4 / 0.46 ≈ 0.54.
  const double off = SyntheticRenderer::kOffsetDn12;
  EXPECT_NEAR((cv::mean(*white)[0] - off) / (cv::mean(*band)[0] - off), 0.99 / 4 / 0.4585, 0.02);
  EXPECT_EQ(rig_->world()->target(), drivers::simulation::Target::Scene);
}

// A camera without an exposure-end signal (Aravis, V4L2) gets no overlap: each next band is commanded once
// the frame is in, and every band is captured.
TEST_F(SequencerTest, ACameraThatCannotTellTheExposureEndStillCapturesEveryBand) {
  ccd_->no_exposure_end = true;
  CaptureRequest req;
  req.wavelengths_nm = {520, 560, 600};
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  EXPECT_THAT(
      log_->names({"lctf.setWavelength", "ccd.trigger", "ccd.waitFrame"}),
      ElementsAre("lctf.setWavelength(520)", "ccd.trigger", "ccd.waitFrame", "lctf.setWavelength(560)",
                  "ccd.trigger", "ccd.waitFrame", "lctf.setWavelength(600)", "ccd.trigger", "ccd.waitFrame"));
  for (const BandEntry& b : r.manifest.bands) EXPECT_NEAR(marker(r, b.file), b.wavelength_nm, kMarkerTolNm);
}

// Every CCD frame's stream statistics (the simulated camera counts its frames) reach the manifest on disk:
// one acquisition per frame, one frame completed, none damaged or lost.
TEST_F(SequencerTest, EveryFrameRecordsItsStreamStatisticsInTheManifest) {
  CaptureRequest req;
  req.wavelengths_nm = {540, 580};
  req.white = req.dark = true;
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  auto m = store_->readManifest(r.id);
  ASSERT_TRUE(m.ok()) << m.status();
  const capture::StreamRecord one_frame{.completed_frames = 1};
  for (const BandEntry& b : m->bands) {
    EXPECT_EQ(b.stream, one_frame) << b.file;
    EXPECT_EQ(b.white_stream, one_frame) << b.white;
    EXPECT_EQ(b.dark_stream, one_frame) << b.dark;
  }
}

TEST_F(SequencerTest, ReferenceCaptureThenSubjectCaptureUsingIt) {
  CaptureRequest ref;
  ref.kind = CaptureKind::Reference;
  ref.wavelengths_nm = {520, 560};
  const CaptureResult rr = capture(ref);
  ASSERT_EQ(rr.state, CaptureState::Complete) << rr.error;
  EXPECT_EQ(rr.manifest.kind, CaptureKind::Reference);
  EXPECT_FALSE(rr.manifest.dslr.has_value());
  EXPECT_EQ(rr.manifest.files.size(), 4u);  // white + dark per band, no DSLR, no bands
  EXPECT_TRUE(rr.manifest.bands[0].file.empty());

  CaptureRequest subj;
  subj.wavelengths_nm = {560};
  subj.references_from = rr.id;
  const CaptureResult sr = capture(subj);
  ASSERT_EQ(sr.state, CaptureState::Complete) << sr.error;
  EXPECT_EQ(sr.manifest.references_from, rr.id);
  EXPECT_EQ(sr.manifest.bands[0].white, rr.manifest.bands[1].white);  // 560 nm is the reference's band 1
  EXPECT_EQ(sr.manifest.bands[0].dark, rr.manifest.bands[1].dark);
  EXPECT_EQ(sr.manifest.files.size(), 2u);  // its own DSLR shot and band only

  CaptureRequest missing;
  missing.wavelengths_nm = {600};
  missing.references_from = rr.id;
  Status st = planError(missing);
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(st), HasSubstr("no white frame at 600 nm (it has 520, 560)"));
  CaptureRequest other_mode = subj;
  other_mode.mode = SpectralMode::Ol490;
  EXPECT_THAT(messageOf(planError(other_mode)), HasSubstr("taken in lctf mode"));
}

// The white/dark frames keep the gain they were taken with, also when a later capture at another gain reuses
// them: reflectance normalises each frame by its own exposure × gain.
TEST_F(SequencerTest, WhiteAndDarkGainAreRecordedAndCarriedToCapturesUsingThem) {
  auto setGain = [&](double g) {
    drivers::FrameSettings s = ccd_->settings();
    s.gain = g;
    ASSERT_TRUE(ccd_->configure(s).ok());
  };
  setGain(2.0);
  CaptureRequest ref;
  ref.kind = CaptureKind::Reference;
  ref.wavelengths_nm = {520, 560};
  const CaptureResult rr = capture(ref);
  ASSERT_EQ(rr.state, CaptureState::Complete) << rr.error;
  EXPECT_DOUBLE_EQ(rr.manifest.bands[1].white_gain, 2.0);
  EXPECT_DOUBLE_EQ(rr.manifest.bands[1].dark_gain, 2.0);

  setGain(1.0);
  CaptureRequest subj;
  subj.wavelengths_nm = {560};
  subj.references_from = rr.id;
  const CaptureResult sr = capture(subj);
  ASSERT_EQ(sr.state, CaptureState::Complete) << sr.error;
  auto m = store_->readManifest(sr.id);  // what core/ reads
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_DOUBLE_EQ(m->bands[0].gain, 1.0);
  EXPECT_DOUBLE_EQ(m->bands[0].white_gain, 2.0);
  EXPECT_DOUBLE_EQ(m->bands[0].dark_gain, 2.0);

  // A reference manifest written before white_gain existed: its band gain is the white's.
  Manifest old = rr.manifest;
  for (BandEntry& b : old.bands) b.white_gain = b.dark_gain = 0;
  ASSERT_TRUE(store_->writeManifest(old).ok());
  const CaptureResult sr2 = capture(subj);
  ASSERT_EQ(sr2.state, CaptureState::Complete) << sr2.error;
  EXPECT_DOUBLE_EQ(sr2.manifest.bands[0].white_gain, 2.0);

  // Whites and darks taken in the capture itself carry the capture's gain.
  CaptureRequest same;
  same.wavelengths_nm = {540};
  same.white = same.dark = true;
  const CaptureResult s3 = capture(same);
  ASSERT_EQ(s3.state, CaptureState::Complete) << s3.error;
  EXPECT_DOUBLE_EQ(s3.manifest.bands[0].white_gain, 1.0);
  EXPECT_DOUBLE_EQ(s3.manifest.bands[0].dark_gain, 1.0);
}

TEST_F(SequencerTest, AbortDuringAnExposureDropsThatFrameAndKeepsTheFinishedOnes) {
  int triggers = 0;
  log_->before = [&](const std::string& what) {
    if (what == "ccd.waitFrame" && ++triggers == 3) control_.abort("aborted by the operator");
  };
  CaptureRequest req;
  req.wavelengths_nm = {520, 540, 560, 580, 600};
  const CaptureResult r = capture(req);
  EXPECT_EQ(r.state, CaptureState::Aborted);
  EXPECT_THAT(r.error, HasSubstr("aborted by the operator"));
  // DSLR + the two bands that finished before the third exposure was cut short.
  EXPECT_EQ(r.manifest.files.size(), 3u);
  EXPECT_EQ(r.manifest.steps_done, 3);
  EXPECT_FALSE(fs::exists(file(r, "spectral/band_02_560nm.tiff")));
  expectFilesMatchManifest(r);
  auto on_disk = store_->readManifest(r.id);
  EXPECT_EQ(on_disk->state, CaptureState::Aborted);
  EXPECT_FALSE(*rig_->lamp()->outputOn());  // lights restored to their state before the capture
  EXPECT_EQ(events_.back().type, ProgressEvent::Type::Finished);
  EXPECT_EQ(events_.back().state, CaptureState::Aborted);
}

TEST_F(SequencerTest, StopAfterStepLetsTheRunningStepFinish) {
  CaptureRequest req;
  req.wavelengths_nm = {520, 540, 560};
  const CaptureResult r = capture(req, [&](const ProgressEvent& ev) {
    if (ev.type == ProgressEvent::Type::StepStarted && ev.step == 2)
      control_.stopAfterStep("daemon stopping (SIGTERM)");
  });
  EXPECT_EQ(r.state, CaptureState::Aborted);
  EXPECT_THAT(r.error, HasSubstr("SIGTERM"));
  EXPECT_EQ(r.manifest.steps_done, 3);  // DSLR, band 0 and band 1 (running when the stop came) are kept
  EXPECT_TRUE(fs::exists(file(r, "spectral/band_01_540nm.tiff")));
  expectFilesMatchManifest(r);
}

TEST_F(SequencerTest, CorruptFrameIsRetriedOnce) {
  ASSERT_TRUE(rig_->ccd()->properties().set("sim_fault_after", int64_t{1}).ok());
  ASSERT_TRUE(rig_->ccd()->properties().set("sim_fault", std::string("bad_frame")).ok());
  CaptureRequest req;
  req.wavelengths_nm = {520, 540};
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  const bool retried = std::any_of(events_.begin(), events_.end(), [](const ProgressEvent& e) {
    return e.type == ProgressEvent::Type::Retrying && e.message.find("corrupt") != std::string::npos;
  });
  EXPECT_TRUE(retried);
  EXPECT_NEAR(marker(r, r.manifest.bands[1].file), 540, kMarkerTolNm);
}

// A failure after three files (the camera vanishing: two bands, then the DSLR's picture fetched after the
// sweep; the full disk: three bands, and no room for the picture): the capture fails naming the cause, and
// every finished frame stays on disk and in the manifest and catalogue.
struct MidSweepFailure {
  std::string name;
  void (SequencerTest::*arm)();
  std::vector<std::string> error_names;
};

class SequencerFailureTest : public SequencerTest, public ::testing::WithParamInterface<MidSweepFailure> {};

TEST_P(SequencerFailureTest, FailsTheCaptureButKeepsFinishedFrames) {
  (this->*GetParam().arm)();
  CaptureRequest req;
  req.wavelengths_nm = {520, 540, 560, 580};
  const CaptureResult r = capture(req);
  EXPECT_EQ(r.state, CaptureState::Failed);
  for (const std::string& s : GetParam().error_names) EXPECT_THAT(r.error, HasSubstr(s));
  EXPECT_EQ(r.manifest.files.size(), 3u);
  expectFilesMatchManifest(r);
  EXPECT_EQ((*catalogue_->get(r.id))->state, CaptureState::Failed);
}

INSTANTIATE_TEST_SUITE_P(
    MidSweep, SequencerFailureTest,
    ::testing::Values(MidSweepFailure{"CameraVanishing",
                                      &SequencerTest::armCameraDisconnectAfterTwoFrames,
                                      {"step 3 (band 560 nm)", "ccd (sim): camera vanished"}},
                      MidSweepFailure{"DiskFull",
                                      &SequencerTest::armDiskFullAfterThreeFiles,
                                      {"No space left on device", "free disk space"}}),
    [](const ::testing::TestParamInfo<MidSweepFailure>& info) { return info.param.name; });

// The DSLR's picture is fetched after the sweep; a corrupt transfer is shot again then, with the scene and
// the lights as the shot wants them.
TEST_F(SequencerTest, ACorruptDslrTransferIsShotAgainAfterTheSweep) {
  ASSERT_TRUE(rig_->dslr()->properties().set("sim_fault", std::string("bad_frame")).ok());
  CaptureRequest req;
  req.wavelengths_nm = {520, 560};
  req.white = true;
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  const bool shot_again = std::any_of(events_.begin(), events_.end(), [](const ProgressEvent& e) {
    return e.type == ProgressEvent::Type::Retrying && e.step_kind == StepKind::Dslr &&
           e.message.find("shooting again after: dslr (sim): downloaded picture is corrupt") !=
               std::string::npos;
  });
  EXPECT_TRUE(shot_again);
  // The white tile was taken away for the second shot.
  EXPECT_THAT(log_->names({"target(", "dslr."}),
              ElementsAre("dslr.capture", "target(white)", "target(scene)", "dslr.capture"));
  ASSERT_TRUE(r.manifest.dslr.has_value());
  expectFilesMatchManifest(r);
}

TEST_F(SequencerTest, ADeviceLostOnceMidSweepIsReopenedAndTheStepTakenAgain) {
  ASSERT_TRUE(rig_->ccd()->properties().set("sim_fault_after", int64_t{1}).ok());
  ASSERT_TRUE(rig_->ccd()->properties().set("sim_fault", std::string("disconnect")).ok());
  CaptureRequest req;
  req.wavelengths_nm = {520, 560, 600};
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  const bool reopened = std::any_of(events_.begin(), events_.end(), [](const ProgressEvent& e) {
    return e.type == ProgressEvent::Type::Retrying && e.step == 2 &&
           e.message.find("reopened the devices after: ccd (sim): camera vanished") != std::string::npos;
  });
  EXPECT_TRUE(reopened);
  for (const BandEntry& b : r.manifest.bands) EXPECT_NEAR(marker(r, b.file), b.wavelength_nm, kMarkerTolNm);
  expectFilesMatchManifest(r);
}

TEST_F(SequencerTest, AHardwareTriggeredSweepPulsesTheTriggerLine) {
  config_.trigger_line = "ccd_trigger";
  makeSequencer();
  CaptureRequest req;
  req.wavelengths_nm = {520, 600};
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  EXPECT_THAT(log_->names({"ccd.trigger"}), ::testing::IsEmpty());  // no software trigger
  EXPECT_EQ(rig_->world()->risingEdges("ccd_trigger"), 2u);
  for (const BandEntry& b : r.manifest.bands) EXPECT_NEAR(marker(r, b.file), b.wavelength_nm, kMarkerTolNm);
  config_.trigger_line = "flash";
  makeSequencer();
  EXPECT_THAT(messageOf(planError(req)), HasSubstr("'flash' is not an output line"));
}

TEST_F(SequencerTest, TheNextPlanReconnectsACameraThatVanishedMidSweep) {
  armCameraDisconnectAfterTwoFrames();
  CaptureRequest req;
  req.wavelengths_nm = {520, 540, 560, 580};
  ASSERT_EQ(capture(req).state, CaptureState::Failed);
  EXPECT_TRUE(sequencer_->plan(req).ok());
  EXPECT_EQ(rig_->ccd()->state(), drivers::DeviceState::Ready);
}

TEST_F(SequencerTest, RefusesToStartWithoutEnoughFreeSpace) {
  hooks_.free_bytes = [](const fs::path&) -> StatusOr<uint64_t> { return uint64_t(1) << 20; };
  makeSequencer();
  Status st = planError(CaptureRequest{});
  EXPECT_EQ(st.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(messageOf(st), HasSubstr("1.0 MiB free"));
  EXPECT_TRUE(store_->listCaptures().empty());  // nothing was created
}

TEST_F(SequencerTest, PlanRejectsBadRequestsWithWhatToFix) {
  CaptureRequest r;
  r.wavelengths_nm = {380};
  EXPECT_EQ(planError(r).code(), absl::StatusCode::kOutOfRange);
  EXPECT_THAT(messageOf(planError(r)), HasSubstr("outside the LCTF's range [400, 720] nm"));
  r.mode = SpectralMode::Ol490;
  EXPECT_TRUE(planError(r).ok());  // the OL490 reaches 380 nm
  r = {};
  r.exposures_s = {2.0};
  EXPECT_THAT(messageOf(planError(r)), HasSubstr("exposure 2 s for 520 nm is outside the allowed 0.05–1 s"));
  r.exposures_s = {0.1, 0.2};
  EXPECT_THAT(messageOf(planError(r)), HasSubstr("2 exposure values for 5 wavelengths"));
  r = {};
  r.wavelengths_nm = {540, 540};
  EXPECT_THAT(messageOf(planError(r)), HasSubstr("540 nm is listed twice"));
  r = {};
  r.white = true;
  r.references_from = "20260101T000000Z-000000";
  EXPECT_EQ(planError(r).code(), absl::StatusCode::kInvalidArgument);
  r.white = false;
  EXPECT_EQ(planError(r).code(), absl::StatusCode::kNotFound);
  RigDevices no_lctf = devices();
  no_lctf.lctf = nullptr;
  Sequencer s(no_lctf, *store_, nullptr, config_, 0, clock_, quietLogger());
  EXPECT_THAT(messageOf(s.plan(CaptureRequest{}).status()), HasSubstr("no 'lctf' device"));
  RigDevices manual = devices();
  manual.white_target = nullptr;
  Sequencer m(manual, *store_, nullptr, config_, 0, clock_, quietLogger());
  CaptureRequest w;
  w.white = true;
  EXPECT_THAT(messageOf(m.plan(w).status()), HasSubstr("separate reference capture"));
}

// A real rig places no tile and its camera sees the room: the capture asks the operator (OperatorPrompt
// events) and waits for each acknowledgement.
TEST_F(SequencerTest, WithoutAWhiteTargetTheOperatorIsAskedForTheTileAndTheLensCap) {
  RigDevices real = devices();
  real.white_target = nullptr;
  real.dark_needs_cap = true;
  std::vector<std::string> asked;
  real.ask_operator = [&](const std::string& owner, const OperatorAction& a, const std::string&,
                          const std::function<void(uint64_t)>& announce, std::stop_token) {
    const std::string action = toString(a);
    asked.push_back(action);
    announce(asked.size());
    rig_->world()->setTarget(action == "place_white_tile" ? drivers::Target::WhiteReference
                                                          : drivers::Target::Scene);  // the operator's hands
    EXPECT_FALSE(owner.empty());
    return OkStatus();
  };
  sequencer_ =
      std::make_unique<Sequencer>(real, *store_, catalogue_.get(), config_, 0, clock_, quietLogger());
  CaptureRequest req;
  req.wavelengths_nm = {540};
  req.white = req.dark = true;
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  EXPECT_THAT(asked, ElementsAre("place_white_tile", "cap_lens"));
  std::vector<std::string> prompts;
  for (const auto& e : events_)
    if (e.type == ProgressEvent::Type::OperatorPrompt)
      prompts.push_back(toString(e.prompt_action) + " " + e.message);
  ASSERT_EQ(prompts.size(), 2u);
  EXPECT_THAT(prompts[0],
              HasSubstr("place_white_tile place the white reference tile under the mirror tube, then "
                        "acknowledge: mvhsictl ack "));
  // The white frame saw the tile the operator placed.
  auto white = io::readTiff(file(r, r.manifest.bands[0].white));
  auto band = io::readTiff(file(r, r.manifest.bands[0].file));
  ASSERT_TRUE(white.ok() && band.ok());
  EXPECT_GT(cv::mean(*white)[0], cv::mean(*band)[0] * 0.25 * 1.5);
}

// The reference capture on a real rig ends with the tile under the tube and the lens capped. The next
// capture must not take its DSLR shot of the tile or its bands through the cap: it asks for both to be undone
// first, and its frames see the subject.
TEST_F(SequencerTest, WhatTheLastCaptureLeftAtTheRigIsUndoneBeforeTheNextSubjectFrames) {
  RigDevices real = devices();
  real.white_target = nullptr;
  real.dark_needs_cap = true;
  std::vector<std::string> asked;
  real.ask_operator = [&](const std::string&, const OperatorAction& a, const std::string&,
                          const std::function<void(uint64_t)>& announce, std::stop_token) {
    const std::string action = toString(a);
    asked.push_back(action);
    announce(asked.size());
    if (action == "place_white_tile") rig_->world()->setTarget(drivers::Target::WhiteReference);
    if (action == "remove_white_tile") rig_->world()->setTarget(drivers::Target::Scene);
    return OkStatus();
  };
  sequencer_ =
      std::make_unique<Sequencer>(real, *store_, catalogue_.get(), config_, 0, clock_, quietLogger());
  CaptureRequest ref;
  ref.kind = CaptureKind::Reference;
  ref.wavelengths_nm = {540};
  const CaptureResult reference = capture(ref);
  ASSERT_EQ(reference.state, CaptureState::Complete) << reference.error;
  EXPECT_THAT(asked, ElementsAre("place_white_tile", "cap_lens"));

  asked.clear();
  CaptureRequest subject;
  subject.wavelengths_nm = {540};
  subject.references_from = reference.id;
  const CaptureResult r = capture(subject);
  ASSERT_EQ(r.state, CaptureState::Complete) << r.error;
  EXPECT_THAT(asked, ElementsAre("remove_white_tile", "uncap_lens"));
  // A third capture finds the rig as the operator left it: nothing to ask.
  asked.clear();
  ASSERT_EQ(capture(subject).state, CaptureState::Complete);
  EXPECT_TRUE(asked.empty());
}

TEST_F(SequencerTest, ProgressReportsEveryStepWithItsFileAndChecksum) {
  CaptureRequest req;
  req.wavelengths_nm = {520, 540};
  const CaptureResult r = capture(req);
  ASSERT_EQ(r.state, CaptureState::Complete);
  std::vector<std::string> kinds;
  for (const auto& e : events_) {
    EXPECT_EQ(e.capture_id, r.id);
    EXPECT_EQ(e.total_steps, 3);
    if (e.type == ProgressEvent::Type::StepFinished) {
      ASSERT_TRUE(e.file.has_value());
      EXPECT_EQ(*sha256File(file(r, e.file->path)), e.file->sha256);
      kinds.push_back(std::string(toString(e.step_kind)));
    }
  }
  // The DSLR transfers its picture during the sweep: its step finishes when the picture is fetched after it.
  EXPECT_THAT(kinds, ElementsAre("band", "band", "dslr"));
  EXPECT_EQ(events_.front().type, ProgressEvent::Type::Started);
  EXPECT_EQ(events_.back().state, CaptureState::Complete);
}

// The data volume is full when the final manifest is written (every frame already is): the capture is not
// reported complete but failed, with ResourceExhausted's text naming manifest.json; the manifest of the
// step before stays on disk intact, and start-up reconciliation recovers the last frame it did not list.
TEST_F(SequencerTest, AFullDiskAtTheFinalManifestFailsTheCaptureAndKeepsEveryFrame) {
  bool full = false;
  hooks_.before_write = [&](const fs::path& p, uint64_t) -> Status {
    if (full && p.filename() == "manifest.json")
      return absl::ResourceExhaustedError(fmt::format(
          "cannot write {}: No space left on device (free disk space on the data volume)", p.string()));
    return OkStatus();
  };
  makeSequencer();
  CaptureRequest req;
  req.wavelengths_nm = {520, 540};
  int finished = 0;
  const CaptureResult r = capture(req, [&](const ProgressEvent& e) {
    if (e.type == ProgressEvent::Type::StepFinished) full = ++finished == e.total_steps;
  });
  ASSERT_EQ(finished, 3);
  EXPECT_EQ(r.state, CaptureState::Failed);
  EXPECT_THAT(r.error, HasSubstr("writing manifest.json"));
  EXPECT_THAT(r.error, HasSubstr("free disk space"));
  EXPECT_EQ(events_.back().state, CaptureState::Failed);
  EXPECT_EQ(events_.back().error, r.error);
  EXPECT_EQ((*catalogue_->get(r.id))->state, CaptureState::Failed);
  // What is on disk: the previous manifest, readable, its frames intact; the last frame written beside it.
  auto on_disk = store_->readManifest(r.id);
  ASSERT_TRUE(on_disk.ok()) << on_disk.status();
  EXPECT_EQ(on_disk->state, CaptureState::InProgress);
  EXPECT_EQ(on_disk->files.size(), 2u);
  for (const auto& f : on_disk->files) EXPECT_EQ(*sha256File(file(r, f.path)), f.sha256) << f.path;
  for (const auto& e : events_) {
    if (e.type == ProgressEvent::Type::StepFinished) {
      EXPECT_EQ(*sha256File(file(r, e.file->path)), e.file->sha256) << e.file->path;
    }
  }

  // Space freed, the daemon restarted: the capture is incomplete with all three frames, none corrupt.
  CaptureStore freed(dir_);
  ASSERT_TRUE(reconcile(freed, *catalogue_, "2026-01-01T00:00:00.000Z").ok());
  auto m = freed.readManifest(r.id);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->state, CaptureState::Incomplete);
  EXPECT_EQ(m->files.size() + m->recovered_files.size(), 3u);
  for (const auto* list : {&m->files, &m->recovered_files})
    for (const auto& f : *list) EXPECT_EQ(*sha256File(file(r, f.path)), f.sha256) << f.path;
  EXPECT_EQ((*catalogue_->get(r.id))->state, CaptureState::Incomplete);
}

// The volume fills up at a per-step manifest rewrite mid-sweep and stays full: the capture stops there and
// fails naming manifest.json; the manifest before stays intact, and nothing a client was told is written is
// lost.
TEST_F(SequencerTest, AFullDiskAtAStepManifestStopsTheCaptureAndKeepsWhatWasWritten) {
  int manifests = 0;
  bool full = false;
  hooks_.before_write = [&](const fs::path& p, uint64_t) -> Status {
    if (p.filename() == "manifest.json" && ++manifests == 3) full = true;  // the start, band 0, then band 1
    if (full)
      return absl::ResourceExhaustedError(fmt::format(
          "cannot write {}: No space left on device (free disk space on the data volume)", p.string()));
    return OkStatus();
  };
  makeSequencer();
  CaptureRequest req;
  req.wavelengths_nm = {520, 540, 560, 580};
  const CaptureResult r = capture(req);
  EXPECT_EQ(r.state, CaptureState::Failed);
  EXPECT_THAT(r.error, HasSubstr("manifest.json"));
  EXPECT_THAT(r.error, HasSubstr("No space left on device"));
  auto on_disk = store_->readManifest(r.id);
  ASSERT_TRUE(on_disk.ok()) << on_disk.status();
  EXPECT_EQ(on_disk->state, CaptureState::InProgress);
  EXPECT_EQ(on_disk->steps_done, 1);
  for (const auto& f : on_disk->files) EXPECT_EQ(*sha256File(file(r, f.path)), f.sha256) << f.path;
  int reported = 0;
  for (const auto& e : events_) {
    if (e.type != ProgressEvent::Type::StepFinished) continue;
    ++reported;
    EXPECT_EQ(*sha256File(file(r, e.file->path)), e.file->sha256) << e.file->path;
  }
  EXPECT_EQ(reported, 1);
  EXPECT_FALSE(fs::exists(file(r, "spectral/band_02_560nm.tiff")));  // nothing written once it was full
}

// A real crash: the capture runs in a child process that dies (_exit) in the middle of writing the fourth
// CCD frame (the DSLR's picture is fetched after the sweep), leaving a torn temporary. After "restart"
// (reconcile in the parent) the capture is incomplete, no partial file is presented as complete, and every
// finished frame is intact.
TEST_F(SequencerTest, CrashMidWriteLeavesNoPartialFileAndRecoveryKeepsFinishedFrames) {
  catalogue_.reset();  // an SQLite connection must not cross fork()
  sequencer_.reset();
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    int tiffs = 0;
    StorageHooks crash;
    crash.before_write = [&](const fs::path& p, uint64_t bytes) -> Status {
      if (p.extension() == ".tiff" && ++tiffs == 4) {  // bands 0, 1 and 2 written; die in band 3
        std::ofstream(p.parent_path() / ("." + p.filename().string() + ".tmp-Xy12Zw"))
            << std::string(bytes / 2, 'x');
        ::_exit(42);
      }
      return OkStatus();
    };
    CaptureStore store(dir_, crash);
    auto cat = Catalogue::open(store.cataloguePath());
    Sequencer seq(devices(), store, cat->get(), config_, 0, clock_, quietLogger());
    CaptureRequest req;
    req.wavelengths_nm = {520, 540, 560, 580};
    auto plan = seq.plan(req);
    if (!plan.ok()) ::_exit(1);
    CaptureControl control;
    seq.run(*plan, control, [](const ProgressEvent&) {});
    ::_exit(0);  // not reached: the hook kills the child
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 42);

  CaptureStore store(dir_);
  auto ids = store.listCaptures();
  ASSERT_EQ(ids.size(), 1u);
  auto before = store.readManifest(ids[0]);
  ASSERT_TRUE(before.ok());
  EXPECT_EQ(before->state, CaptureState::InProgress);  // what the crash left
  auto cat = Catalogue::open(store.cataloguePath());
  ASSERT_TRUE(cat.ok());
  EXPECT_EQ((*(*cat)->get(ids[0]))->state, CaptureState::InProgress);
  auto report = reconcile(store, **cat, "2026-01-01T00:00:00.000Z");
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->temporaries_removed, 1);
  auto m = store.readManifest(ids[0]);
  EXPECT_EQ(m->state, CaptureState::Incomplete);
  EXPECT_EQ(m->steps_done, 3);
  ASSERT_EQ(m->files.size(), 3u);
  for (const auto& f : m->files) {
    EXPECT_FALSE(f.corrupt);
    EXPECT_EQ(*sha256File(store.captureDir(ids[0]) / f.path), f.sha256);
  }
  EXPECT_FALSE(fs::exists(store.captureDir(ids[0]) / "spectral/band_03_580nm.tiff"));
  EXPECT_TRUE(m->recovered_files.empty());
  EXPECT_EQ((*(*cat)->get(ids[0]))->state, CaptureState::Incomplete);
}

}  // namespace
}  // namespace mvhsi::daemon
