// SPDX-License-Identifier: Apache-2.0
// The capture format's one manifest reader: every version the project has written reads, the writer
// round-trips exactly, and malformed manifests are refused naming the file and the field.
#include "core/capture/manifest.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/base/atomic_file.h"
#include "tests/core/spectral/temp_dir.h"

namespace mvhsi::capture {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

// What mvhsid wrote before white_gain/dark_gain existed (a reference capture's band, then a subject band
// using it): the band's gain applies to the white and dark frames.
constexpr const char* kDaemonBeforeReferenceGains = R"({
  "schema": "mvhsi.capture/1", "capture_id": "20261214T171120Z-3f9a0c", "state": "complete", "error": "",
  "kind": "subject", "subject_id": "P-0042", "session_id": "", "notes": "", "mode": "lctf",
  "software": {"name": "mvhsid", "version": "0.1.0", "git": "abc1234"},
  "rig": {"name": "simulated-rig", "config_sha256": "00", "calibration": {"id": "", "sha256": ""}},
  "scene": {"name": "wound_model", "time_s": 0.0},
  "started_at": "2026-12-14T17:11:20.123Z", "finished_at": "2026-12-14T17:11:31.456Z",
  "devices": {"ccd": {"backend": "sim", "model": "C4742", "serial": "1", "firmware": "", "properties": {"gain": 2.0}}},
  "dslr": {"file": "dslr/multiview.tiff", "iso": 200, "shutter_s": 0.0167, "aperture_f": 8.0, "bit_depth": 8,
           "width": 4288, "height": 2848, "captured_at": "2026-12-14T17:11:21.000Z"},
  "bands": [{"index": 0, "wavelength_nm": 520.0, "fwhm_nm": 7.0, "exposure_s": 0.2, "gain": 2.0, "binning": 1,
             "bit_depth": 12, "file": "spectral/band_00_520nm.tiff", "captured_at": "2026-12-14T17:11:22.000Z",
             "sensor_temperature_c": -30.0, "white": "reference/white_00_520nm.tiff", "white_exposure_s": 0.05,
             "dark": "reference/dark_00_520nm.tiff", "dark_exposure_s": 0.2}],
  "references_from": "",
  "files": [{"path": "dslr/multiview.tiff", "sha256": "aa", "bytes": 36636672, "role": "dslr"}],
  "steps_total": 4, "steps_done": 4})";

// What `mvhsi sim render` writes: no devices, no steps, rig.truth, truth files.
constexpr const char* kSimRender = R"({
  "schema": "mvhsi.capture/1", "capture_id": "sim-wound_model-shot", "state": "complete", "error": "",
  "kind": "subject", "subject_id": "simulated", "session_id": "wound_model", "notes": "a wound", "mode": "ol490",
  "software": {"name": "mvhsi sim", "version": "0.1.0", "git": "abc1234"},
  "rig": {"name": "simulated-rig", "truth": "../rig_truth.json"}, "scene": {"name": "wound_model", "time_s": 0.0},
  "started_at": "2026-12-14T17:11:20Z",
  "dslr": {"file": "dslr/multiview.tiff", "iso": 200, "shutter_s": 0.0167, "aperture_f": 8.0, "bit_depth": 8,
           "width": 4288, "height": 2848, "captured_at": "2026-12-14T17:11:20Z"},
  "bands": [{"index": 0, "wavelength_nm": 560, "fwhm_nm": 2, "exposure_s": 0.1, "gain": 1, "binning": 1,
             "bit_depth": 12, "file": "spectral/band_00_560nm.tiff", "captured_at": "2026-12-14T17:11:20Z",
             "sensor_temperature_c": -30.0, "white": "reference/white_00_560nm.tiff", "white_exposure_s": 0.1,
             "dark": "reference/dark_00_560nm.tiff", "dark_exposure_s": 0.1}],
  "references_from": "",
  "files": [{"path": "truth/ccd_sto2.tiff", "sha256": "bb", "bytes": 10, "role": "truth"}],
  "finished_at": "2026-12-14T17:11:25Z"})";

// A capture made by hand (the tests of core/): only what readers need, no sizes, no dark exposure.
constexpr const char* kByHand = R"({
  "schema": "mvhsi.capture/1", "capture_id": "c1", "state": "complete",
  "bands": [{"index": 0, "wavelength_nm": 540, "exposure_s": 0.3, "file": "spectral/b.tiff", "dark": "d.tiff"}],
  "files": [{"path": "spectral/b.tiff", "sha256": "cc", "role": "band"}]})";

TEST(Manifest, UtcTimestampsReadBackAsWritten) {
  const auto t = std::chrono::system_clock::time_point(std::chrono::milliseconds(1798156417205));
  const std::string text = formatUtc(t);
  EXPECT_EQ(text, "2026-12-24T23:53:37.205Z");
  const auto back = parseUtc(text);
  ASSERT_TRUE(back.has_value());
  EXPECT_NEAR(std::chrono::duration<double>(*back - t).count(), 0.0, 1e-6);
  EXPECT_TRUE(parseUtc("2026-12-25T00:33:37Z").has_value());
  for (const char* bad : {"", "2026-12-25", "2026-12-25T00:33:37", "2026-13-25T00:33:37Z",
                          "2026-12-25T00:33:37.Z", "2026-12-25T00:33:37.2Zjunk"})
    EXPECT_FALSE(parseUtc(bad).has_value()) << bad;
}

// A cube's StO2 stands for the middle of its sweep: with bands whose exposures start 0.1, 0.6 and 1.1 s after
// the capture's start and last 0.2 s, that is 0.7 s.
TEST(Manifest, TheSweepsMiddleIsTheMeanOfTheExposuresMiddles) {
  Manifest m;
  m.started_at = "2026-12-25T00:00:10.000Z";
  for (const char* at :
       {"2026-12-25T00:00:10.100Z", "2026-12-25T00:00:10.600Z", "2026-12-25T00:00:11.100Z"}) {
    BandEntry b;
    b.exposure_s = 0.2;
    b.captured_at = at;
    m.bands.push_back(b);
  }
  const auto mid = sweepMiddleOffsetS(m);
  ASSERT_TRUE(mid.has_value());
  EXPECT_NEAR(*mid, 0.7, 1e-9);
  m.bands[1].captured_at = "not a time";
  EXPECT_FALSE(sweepMiddleOffsetS(m).has_value());
  m.bands.clear();
  EXPECT_FALSE(sweepMiddleOffsetS(m).has_value());
}

TEST(Manifest, ReadsWhatTheDaemonWroteBeforeReferenceGains) {
  auto m = parseManifest(kDaemonBeforeReferenceGains);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->capture_id, "20261214T171120Z-3f9a0c");
  EXPECT_EQ(m->state, CaptureState::Complete);
  ASSERT_EQ(m->bands.size(), 1u);
  const BandEntry& b = m->bands[0];
  EXPECT_DOUBLE_EQ(b.white_gain, 0.0);  // not recorded
  EXPECT_DOUBLE_EQ(b.whiteGain(), 2.0);
  EXPECT_DOUBLE_EQ(b.darkGain(), 2.0);
  EXPECT_DOUBLE_EQ(b.whiteExposure(), 0.05);
  EXPECT_EQ(m->devices.at("ccd").properties["gain"], 2.0);
  ASSERT_TRUE(m->dslr.has_value());
  EXPECT_EQ(m->dslr->width, 4288);
  EXPECT_EQ(m->files.at(0).bytes, 36636672u);
  // Written again, it says the same (the reference gains stay unrecorded).
  EXPECT_EQ(m->toJson(), json::parse(kDaemonBeforeReferenceGains));
}

TEST(Manifest, RecordedReferenceGainsWinOverTheBandGain) {
  json j = json::parse(kDaemonBeforeReferenceGains);
  j["bands"][0]["white_gain"] = 1.5;
  j["bands"][0]["dark_gain"] = 1.25;
  auto m = manifestFromJson(j);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_DOUBLE_EQ(m->bands[0].whiteGain(), 1.5);
  EXPECT_DOUBLE_EQ(m->bands[0].darkGain(), 1.25);
  EXPECT_EQ(m->toJson(), j);
}

TEST(Manifest, ReadsWhatTheSimulatorWrites) {
  auto m = parseManifest(kSimRender);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->mode, SpectralMode::Ol490);
  EXPECT_EQ(m->software.name, "mvhsi sim");
  EXPECT_TRUE(m->devices.empty());
  EXPECT_EQ(m->files.at(0).role, "truth");
  EXPECT_EQ(m->scene->first, "wound_model");
}

TEST(Manifest, ReadsACaptureMadeByHandWithTheDocumentedDefaults) {
  auto m = parseManifest(kByHand);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->kind, CaptureKind::Subject);
  EXPECT_EQ(m->mode, SpectralMode::Lctf);
  EXPECT_FALSE(m->dslr.has_value());
  const BandEntry& b = m->bands.at(0);
  EXPECT_DOUBLE_EQ(b.gain, 1.0);
  EXPECT_EQ(b.bit_depth, 12);
  EXPECT_DOUBLE_EQ(b.dark_exposure_s, 0.3);  // darks are taken at the band's exposure
  EXPECT_DOUBLE_EQ(b.whiteExposure(), 0.3);
  EXPECT_EQ(m->files.at(0).bytes, 0u);
  ASSERT_NE(m->file("spectral/b.tiff"), nullptr);
  EXPECT_EQ(m->file("spectral/b.tiff")->sha256, "cc");
  EXPECT_EQ(m->file("other"), nullptr);
}

TEST(Manifest, WriterRoundTripsEveryField) {
  Manifest m;
  m.capture_id = "20261214T171120Z-3f9a0c";
  m.state = CaptureState::Incomplete;
  m.kind = CaptureKind::Reference;
  m.error = "interrupted";
  m.rig = {"rig", "11", "cal", "22"};
  m.dslr = DslrEntry{
      .file = "dslr/multiview.tiff", .raw_file = "dslr/multiview_raw.tiff", .bayer_pattern = "RGGB"};
  BandEntry b;
  b.index = 3;
  b.wavelength_nm = 532.5;
  b.white = "reference/white_03_532.5nm.tiff";
  b.white_gain = 2;
  b.dark = "reference/dark_03_532.5nm.tiff";
  b.dark_exposure_s = 0;  // a bias frame
  b.white_stream = StreamRecord{.completed_frames = 1, .missing_packets = 1940, .resent_packets = 12};
  b.dark_stream = StreamRecord{.completed_frames = 1, .failed_frames = 2, .lost_frames = 3};
  m.bands = {b};
  m.files = {FileEntry{.path = "a", .sha256 = "01", .bytes = 7, .role = "white", .corrupt = true}};
  m.recovered_files = {FileEntry{.path = "b", .sha256 = "02", .bytes = 9, .role = "dark"}};
  m.steps_total = 3;
  m.steps_done = 1;
  const std::string text = m.dump();
  EXPECT_EQ(text.back(), '\n');
  auto back = parseManifest(text);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->dump(), text);
  EXPECT_DOUBLE_EQ(back->bands[0].dark_exposure_s, 0.0);
  EXPECT_TRUE(back->files[0].corrupt);
  EXPECT_EQ(back->recovered_files.at(0).path, "b");
  EXPECT_FALSE(back->bands[0].stream);  // a reference capture's band has no frame of its own
  EXPECT_EQ(back->bands[0].white_stream, b.white_stream);
  EXPECT_EQ(back->bands[0].dark_stream->lost_frames, 3u);
}

// Manifests written before the stream statistics were recorded read with none.
TEST(Manifest, AManifestWithoutStreamStatisticsReadsWithNone) {
  auto m = parseManifest(kDaemonBeforeReferenceGains);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_FALSE(m->bands[0].stream || m->bands[0].white_stream || m->bands[0].dark_stream);
}

struct Broken {
  const char* name;
  std::function<void(json&)> damage;
  const char* message;  // what the error names
};

class BrokenManifest : public ::testing::TestWithParam<Broken> {};

TEST_P(BrokenManifest, IsRefusedNamingTheFileAndTheField) {
  json j = json::parse(kDaemonBeforeReferenceGains);
  GetParam().damage(j);
  auto m = manifestFromJson(j, "/data/c/manifest.json");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(m.status()), HasSubstr("/data/c/manifest.json: "));
  EXPECT_THAT(messageOf(m.status()), HasSubstr(GetParam().message));
}

INSTANTIATE_TEST_SUITE_P(
    Manifest, BrokenManifest,
    ::testing::Values(
        Broken{"OtherSchema", [](json& j) { j["schema"] = "mvhsi.capture/2"; }, "mvhsi.capture/2"},
        Broken{"NoCaptureId", [](json& j) { j.erase("capture_id"); }, "'capture_id'"},
        Broken{"NoState", [](json& j) { j.erase("state"); }, "'state'"},
        Broken{"UnknownState", [](json& j) { j["state"] = "done"; },
               "field 'state': capture state 'done' unknown"},
        Broken{"UnknownKind", [](json& j) { j["kind"] = "calibration"; },
               "capture kind 'calibration' unknown"},
        Broken{"UnknownMode", [](json& j) { j["mode"] = "laser"; },
               "spectral mode 'laser' unknown (use lctf, ol490)"},
        Broken{"BandWithoutWavelength", [](json& j) { j["bands"][0].erase("wavelength_nm"); },
               "'bands[0].wavelength_nm'"},
        Broken{"WavelengthNotANumber", [](json& j) { j["bands"][0]["wavelength_nm"] = "green"; },
               "'bands[0].wavelength_nm' has the wrong type"},
        Broken{"FileWithoutChecksum", [](json& j) { j["files"][0].erase("sha256"); }, "'files[0].sha256'"},
        Broken{"FilesNotAList", [](json& j) { j["files"] = "x"; }, "'files' is not a list"},
        Broken{"DslrWithoutFile", [](json& j) { j["dslr"].erase("file"); }, "'dslr.file'"},
        Broken{"DeviceModelNotAString", [](json& j) { j["devices"]["ccd"]["model"] = 3; },
               "'devices.ccd.model'"},
        // Found by fuzzing (tests/fuzz/corpus/manifest/regress-*): a float was cast to the integer field.
        Broken{"IndexBeyondInt", [](json& j) { j["bands"][0]["index"] = 2.5e51; },
               "field 'bands[0].index' must be an integer from -2147483648 to 2147483647, got 2.5e+51"},
        Broken{"IndexNotWhole", [](json& j) { j["bands"][0]["index"] = 1.5; },
               "'bands[0].index' must be an integer"},
        Broken{"StreamNotAnObject", [](json& j) { j["bands"][0]["stream"] = 7; },
               "'bands[0].stream' is not an object of counters"},
        Broken{"NegativePacketCount", [](json& j) { j["bands"][0]["dark_stream"]["missing_packets"] = -2; },
               "field 'bands[0].dark_stream.missing_packets' must be an integer from 0 to"},
        Broken{"NegativeByteCount", [](json& j) { j["files"][0]["bytes"] = -1; },
               "field 'files[0].bytes' must be an integer from 0 to"}),
    [](const ::testing::TestParamInfo<Broken>& p) { return p.param.name; });

TEST(Manifest, TextThatIsNotJsonGetsTheCallersCode) {
  EXPECT_EQ(parseManifest("{\"schema\": [}").status().code(), absl::StatusCode::kInvalidArgument);
  auto own = parseManifest("{\"schema\": [}", "manifest.json", absl::StatusCode::kDataLoss);
  EXPECT_EQ(own.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(messageOf(own.status()), HasSubstr("manifest.json: not valid JSON"));
  EXPECT_EQ(parseManifest("[1, 2]").status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(Manifest, ReadsFromACaptureDirectory) {
  mvhsi::testing::TempDir root;
  EXPECT_THAT(messageOf(readManifest(root / "none").status()), HasSubstr("no such capture directory"));
  EXPECT_EQ(readManifest(root.path()).status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(readManifest(root.path()).status()), HasSubstr("no manifest.json"));
  ASSERT_TRUE(writeFileAtomic(root / "manifest.json", kByHand).ok());
  auto m = readManifest(root.path());
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->capture_id, "c1");
}

TEST(Manifest, TimesAreUtcWithMilliseconds) {
  using namespace std::chrono;
  const system_clock::time_point t = sys_days{2026y / 12 / 14} + 17h + 11min + 20s + 123ms;
  EXPECT_EQ(formatUtc(t), "2026-12-14T17:11:20.123Z");
  EXPECT_EQ(formatUtc(system_clock::time_point{} - 1ms), "1969-12-31T23:59:59.999Z");
}

}  // namespace
}  // namespace mvhsi::capture
