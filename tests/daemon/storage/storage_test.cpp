// SPDX-License-Identifier: Apache-2.0
// Capture store, manifest, catalogue and start-up reconciliation.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"
#include "daemon/storage/reconcile.h"
#include "tests/daemon/temp_dir.h"

namespace mvhsi::daemon {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

const std::string kId = "20260101T120000Z-abcdef";

class StorageTest : public testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    store_ = std::make_unique<CaptureStore>(dir_, hooks_);
    ASSERT_TRUE(store_->init().ok());
    auto c = Catalogue::open(store_->cataloguePath());
    ASSERT_TRUE(c.ok()) << c.status();
    catalogue_ = std::move(*c);
  }
  cv::Mat frame(uint16_t v) { return cv::Mat(32, 48, CV_16UC1, cv::Scalar(v)); }
  // An in-progress capture with two finished frames, as a crash would leave it.
  Manifest interrupted() {
    EXPECT_TRUE(store_->createCapture(kId).ok());
    Manifest m;
    m.capture_id = kId;
    m.steps_total = 4;
    for (int i = 0; i < 2; ++i) {
      auto f = store_->writeTiff(kId, fmt::format("spectral/band_0{}_5{}0nm.tiff", i, i),
                                 frame(uint16_t(100 + i)), "band", {});
      EXPECT_TRUE(f.ok());
      m.files.push_back(*f);
      m.steps_done = i + 1;
    }
    EXPECT_TRUE(store_->writeManifest(m).ok());
    EXPECT_TRUE(catalogue_->upsert(CatalogueEntry::fromManifest(m)).ok());
    return m;
  }
  StorageHooks hooks_;
  std::unique_ptr<CaptureStore> store_;
  std::unique_ptr<Catalogue> catalogue_;
};

TEST(CaptureIdTest, SortableUtcTimeAndRandomSuffix) {
  const std::string id =
      makeCaptureId(std::chrono::system_clock::time_point(std::chrono::seconds(1797268280)));
  EXPECT_EQ(id.substr(0, 16), "20261214T171120Z");
  EXPECT_TRUE(isValidCaptureId(id)) << id;
  EXPECT_FALSE(isValidCaptureId("../etc"));
  EXPECT_FALSE(isValidCaptureId("20261214T171120Z-ABCDEF"));  // lower-case hex only
}

TEST(CaptureIdTest, TheNextIdSortsAfterTheNewestEvenWhenTheClockWentBack) {
  const Clock::WallTime t = std::chrono::system_clock::from_time_t(1798115480);  // 2026-12-24T12:31:20Z
  const std::string newest = makeCaptureId(t);
  EXPECT_EQ(newest.substr(0, 16), "20261224T123120Z");
  EXPECT_EQ(captureIdTime(newest), t);
  EXPECT_FALSE(captureIdTime("not-an-id").has_value());
  // Later: the clock's time. Earlier or the same second (clock set back): one second after the newest.
  EXPECT_EQ(nextCaptureId(t + std::chrono::hours(1), newest).substr(0, 16), "20261224T133120Z");
  EXPECT_EQ(nextCaptureId(t - std::chrono::hours(5), newest).substr(0, 16), "20261224T123121Z");
  EXPECT_EQ(nextCaptureId(t, newest).substr(0, 16), "20261224T123121Z");
  EXPECT_EQ(nextCaptureId(t, "").substr(0, 16), "20261224T123120Z");
}

TEST_F(StorageTest, WriteTiffIsAtomicChecksummedAndWriteProtected) {
  ASSERT_TRUE(store_->createCapture(kId).ok());
  auto f = store_->writeTiff(kId, "spectral/band_00_520nm.tiff", frame(7), "band", {});
  ASSERT_TRUE(f.ok()) << f.status();
  const fs::path p = store_->captureDir(kId) / f->path;
  EXPECT_EQ(*sha256File(p), f->sha256);
  EXPECT_EQ(fs::file_size(p), f->bytes);
  struct stat st {};
  ASSERT_EQ(::stat(p.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0444u);
  for (auto& e : fs::recursive_directory_iterator(store_->captureDir(kId)))
    EXPECT_FALSE(isAtomicWriteTemporary(e.path())) << e.path();
  EXPECT_EQ(store_->createCapture(kId).code(), absl::StatusCode::kAlreadyExists);
}

// Frames are stored losslessly compressed (deflate, horizontal predictor), smaller than the raw samples for
// a real image, and OpenCV's reader decodes them to the same pixels.
TEST_F(StorageTest, FramesAreCompressedLosslesslyAndOpenInOpenCv) {
  ASSERT_TRUE(store_->createCapture(kId).ok());
  cv::Mat band(480, 640, CV_16UC1), still(300, 400, CV_8UC3);
  cv::randn(band, 2000, 30);  // a smooth level with the CCD's noise
  cv::randu(still, 0, 4);
  still += cv::Scalar(40, 90, 160);
  auto f = store_->writeTiff(kId, "spectral/band_00_520nm.tiff", band, "band", {});
  auto g = store_->writeTiff(kId, "dslr/multiview.tiff", still, "dslr", {});
  ASSERT_TRUE(f.ok() && g.ok());
  EXPECT_LT(f->bytes, band.total() * band.elemSize() * 3 / 4);
  EXPECT_LT(g->bytes, still.total() * still.elemSize() / 2);
  const fs::path d = store_->captureDir(kId);
  const cv::Mat band_back = cv::imread((d / f->path).string(), cv::IMREAD_UNCHANGED);
  const cv::Mat still_back = cv::imread((d / g->path).string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(band_back.type(), CV_16UC1);
  ASSERT_EQ(still_back.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(band_back, band, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(still_back, still, cv::NORM_INF), 0.0);  // B,G,R as written
}

// Capture frames are the CCD's 16-bit mono and the DSLR's 8/16-bit colour; anything else is a caller's bug.
TEST_F(StorageTest, WriteTiffTakesCaptureFramesOnly) {
  ASSERT_TRUE(store_->createCapture(kId).ok());
  auto f = store_->writeTiff(kId, "spectral/band_00_520nm.tiff", cv::Mat(4, 4, CV_32F), "band", {});
  EXPECT_EQ(f.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(fs::exists(store_->captureDir(kId) / "spectral/band_00_520nm.tiff"));
  for (int type : {CV_16UC1, CV_8UC3, CV_16UC3})
    EXPECT_TRUE(store_->writeTiff(kId, fmt::format("t{}.tiff", type), cv::Mat(4, 4, type), "band", {}).ok());
}

TEST_F(StorageTest, FullDiskFailsTheWriteAndLeavesNoFile) {
  ASSERT_TRUE(store_->createCapture(kId).ok());
  CaptureStore full(dir_, StorageHooks{.before_write = [](const fs::path&, uint64_t) {
                      return absl::ResourceExhaustedError("No space left on device (simulated)");
                    }});
  auto f = full.writeTiff(kId, "spectral/band_00_520nm.tiff", frame(7), "band", {});
  EXPECT_EQ(f.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(messageOf(f.status()), HasSubstr("spectral/band_00_520nm.tiff"));
  EXPECT_FALSE(fs::exists(store_->captureDir(kId) / "spectral/band_00_520nm.tiff"));
}

// The real write path failing part-way, as on a full volume: RLIMIT_FSIZE makes write() stop at the limit
// and then fail (EFBIG; SIGXFSZ ignored), with no root and no mount. Both manifest paths (the durable final
// one and the per-step rewrite) fail with ResourceExhausted naming manifest.json, and the previous manifest
// stays complete, with no temporary left beside it.
TEST_F(StorageTest, AManifestWriteThatRunsOutOfSpaceKeepsThePreviousManifest) {
  const Manifest before = interrupted();
  const auto previous = readFile(store_->captureDir(kId) / "manifest.json");
  ASSERT_TRUE(previous.ok());
  Manifest bigger = before;
  bigger.notes = std::string(8192, 'n');  // larger than the limit below; the old manifest is not rewritten
  for (const bool durable : {true, false}) {
    SCOPED_TRACE(durable ? "durable" : "per-step");
    Status st;
    {
      struct rlimit old_limit {};
      ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old_limit), 0);
      auto* old_handler = ::signal(SIGXFSZ, SIG_IGN);
      struct rlimit small = old_limit;
      small.rlim_cur = 4096;
      ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
      st = store_->writeManifest(bigger, durable);
      ::setrlimit(RLIMIT_FSIZE, &old_limit);
      ::signal(SIGXFSZ, old_handler);
    }
    EXPECT_EQ(st.code(), absl::StatusCode::kResourceExhausted) << st;
    EXPECT_THAT(messageOf(st), HasSubstr(kId + ": writing manifest.json"));
    EXPECT_THAT(messageOf(st), HasSubstr("File too large"));
    EXPECT_EQ(*readFile(store_->captureDir(kId) / "manifest.json"), *previous);
    auto m = store_->readManifest(kId);
    ASSERT_TRUE(m.ok());
    EXPECT_EQ(m->files.size(), 2u);
    for (const auto& e : fs::directory_iterator(store_->captureDir(kId)))
      EXPECT_FALSE(isAtomicWriteTemporary(e.path())) << e.path();
  }
  // Space again: the write goes through.
  EXPECT_TRUE(store_->writeManifest(bigger).ok());
  EXPECT_EQ(store_->readManifest(kId)->notes, bigger.notes);
}

TEST_F(StorageTest, FreeSpaceCheckSaysHowMuchIsMissingAndWhatToDo) {
  CaptureStore small(dir_, StorageHooks{.free_bytes = [](const fs::path&) -> StatusOr<uint64_t> {
                       return uint64_t(50) << 20;
                     }});
  EXPECT_TRUE(small.checkFreeSpace(uint64_t(10) << 20, uint64_t(20) << 20).ok());
  Status st = small.checkFreeSpace(uint64_t(40) << 20, uint64_t(20) << 20);
  EXPECT_EQ(st.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(messageOf(st), HasSubstr("50.0 MiB free"));
  EXPECT_THAT(messageOf(st), HasSubstr("needs 40.0 MiB"));
  EXPECT_THAT(messageOf(st), HasSubstr("free disk space"));
  EXPECT_GT(*store_->freeBytes(), 0u);  // the real statvfs path
}

TEST_F(StorageTest, ManifestRoundTripsThroughJson) {
  Manifest m;
  m.capture_id = kId;
  m.state = CaptureState::Complete;
  m.mode = capture::SpectralMode::Ol490;
  m.scene = std::make_pair(std::string("wound_model"), 12.5);
  m.dslr =
      DslrEntry{.file = "dslr/multiview.tiff", .iso = 200, .shutter_s = 1.0 / 60, .width = 10, .height = 5};
  BandEntry b;
  b.wavelength_nm = 540;
  b.file = "spectral/band_00_540nm.tiff";
  b.white = "reference/white_00_540nm.tiff";
  b.white_exposure_s = 0.05;
  m.bands = {b};
  m.files = {FileEntry{.path = "x", .sha256 = "ab", .bytes = 3, .role = "band"}};
  m.devices["ccd"] = DeviceRecord{"sim", "m", "s", "f", {{"gain", 1.0}}};
  auto back = capture::parseManifest(m.dump());
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->toJson(), m.toJson());
  nlohmann::json j = m.toJson();
  j["schema"] = "other/9";
  EXPECT_EQ(capture::manifestFromJson(j).status().code(), absl::StatusCode::kInvalidArgument);
  j = m.toJson();
  j["bands"][0]["wavelength_nm"] = "green";
  EXPECT_THAT(messageOf(capture::manifestFromJson(j).status()), HasSubstr("wavelength_nm"));
}

TEST_F(StorageTest, CatalogueStoresQueriesAndKeepsProcessingHistory) {
  CatalogueEntry e;
  e.id = kId;
  e.state = CaptureState::Complete;
  e.kind = CaptureKind::Subject;
  e.subject_id = "P-1";
  ASSERT_TRUE(catalogue_->upsert(e).ok());
  ASSERT_TRUE(catalogue_->setProcessing(kId, ProcessingState::Complete, "", "2026-01-01T12:01:00.000Z").ok());
  e.notes = "updated";
  ASSERT_TRUE(catalogue_->upsert(e).ok());  // processing columns survive a manifest update
  auto got = catalogue_->get(kId);
  ASSERT_TRUE(got.ok() && got->has_value());
  EXPECT_EQ((*got)->notes, "updated");
  EXPECT_EQ((*got)->processing_state, ProcessingState::Complete);
  EXPECT_EQ(catalogue_->list(CatalogueQuery{.subject_id = "P-1"})->size(), 1u);
  EXPECT_EQ(catalogue_->list(CatalogueQuery{.subject_id = "P-2"})->size(), 0u);
  EXPECT_EQ(catalogue_->setProcessing("20990101T000000Z-000000", ProcessingState::Failed, "", "").code(),
            absl::StatusCode::kNotFound);
  // A failed processing keeps its code, so a later WatchCapture ends with it.
  ASSERT_TRUE(catalogue_
                  ->setProcessing(kId, ProcessingState::Failed, "no rig", "2026-01-01T12:02:00.000Z",
                                  absl::StatusCode::kNotFound)
                  .ok());
  // Durable: a new connection sees it.
  catalogue_.reset();
  auto again = Catalogue::open(store_->cataloguePath());
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE((*again)->get(kId)->has_value());
  EXPECT_EQ((*(*again)->get(kId))->processing_code, absl::StatusCode::kNotFound);
  ASSERT_TRUE((*again)->remove(kId).ok());
  EXPECT_FALSE((*again)->get(kId)->has_value());
}

// A catalogue an earlier version wrote (no run columns, no processing code) opens, gains the columns, and
// its rows read with no code.
TEST_F(StorageTest, ACatalogueOfAnEarlierVersionGainsTheNewColumns) {
  catalogue_.reset();
  fs::remove(store_->cataloguePath());
  const std::string sql =
      "CREATE TABLE captures (id TEXT PRIMARY KEY, state TEXT NOT NULL, kind TEXT, mode TEXT, subject_id "
      "TEXT, session_id TEXT, notes TEXT, started_at TEXT, finished_at TEXT, error TEXT, references_from "
      "TEXT, files INTEGER, bytes INTEGER, steps_done INTEGER, steps_total INTEGER, processing_state TEXT "
      "DEFAULT '', processing_error TEXT DEFAULT '', processing_finished_at TEXT DEFAULT '');"
      "INSERT INTO captures (id, state, kind, mode, processing_state) VALUES ('" +
      kId + "', 'complete', 'subject', 'lctf', 'failed');";
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(store_->cataloguePath().c_str(), &db), SQLITE_OK);
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);
  auto old = Catalogue::open(store_->cataloguePath());
  ASSERT_TRUE(old.ok()) << old.status();
  auto row = (*old)->get(kId);
  ASSERT_TRUE(row.ok() && row->has_value()) << row.status();
  EXPECT_EQ((*row)->processing_state, ProcessingState::Failed);
  EXPECT_EQ((*row)->processing_code, std::nullopt);
  EXPECT_TRUE((*row)->run_id.empty());
}

TEST_F(StorageTest, ReconcileMarksAnInterruptedCaptureIncompleteAndKeepsVerifiedFrames) {
  const Manifest before = interrupted();
  // The crash happened after a third frame was renamed into place but before the manifest listed it, while
  // a fourth was still being written (its temporary is torn).
  const fs::path dir = store_->captureDir(kId);
  auto third = store_->writeTiff(kId, "spectral/band_02_520nm.tiff", frame(102), "band", {});
  ASSERT_TRUE(third.ok());
  { std::ofstream(dir / "spectral/.band_03_530nm.tiff.tmp-Ab12Cd") << "II*\0partial"; }
  auto report = reconcile(*store_, *catalogue_, "2026-01-01T13:00:00.000Z");
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->interrupted, std::vector<std::string>{kId});
  EXPECT_EQ(report->temporaries_removed, 1);
  EXPECT_FALSE(fs::exists(dir / "spectral/.band_03_530nm.tiff.tmp-Ab12Cd"));

  auto m = store_->readManifest(kId);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->state, CaptureState::Incomplete);
  EXPECT_THAT(m->error, HasSubstr("after 2 of 4 steps"));
  EXPECT_THAT(m->error, HasSubstr("2 finished file(s) kept and verified"));
  ASSERT_EQ(m->files.size(), 2u);  // exactly what was finished and recorded before the crash
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_FALSE(m->files[i].corrupt);
    EXPECT_EQ(m->files[i].sha256, before.files[i].sha256);
    EXPECT_EQ(*sha256File(dir / m->files[i].path), m->files[i].sha256);
  }
  ASSERT_EQ(m->recovered_files.size(), 1u);  // complete but unlisted: kept, flagged as recovered
  EXPECT_EQ(m->recovered_files[0].path, "spectral/band_02_520nm.tiff");
  EXPECT_EQ(m->recovered_files[0].sha256, third->sha256);
  auto row = catalogue_->get(kId);
  EXPECT_EQ((*row)->state, CaptureState::Incomplete);
  EXPECT_EQ((*row)->files, 2);

  // Reconciling again changes nothing: the capture is no longer in progress.
  auto second = reconcile(*store_, *catalogue_, "2026-01-01T14:00:00.000Z");
  ASSERT_TRUE(second.ok());
  EXPECT_TRUE(second->interrupted.empty());
}

TEST_F(StorageTest, ReconcileFlagsAFrameWhoseChecksumNoLongerMatches) {
  const Manifest m = interrupted();
  const fs::path p = store_->captureDir(kId) / m.files[1].path;
  ::chmod(p.c_str(), 0644);
  { std::ofstream(p, std::ios::binary | std::ios::in | std::ios::out).write("XX", 2); }
  auto report = reconcile(*store_, *catalogue_, "now");
  ASSERT_TRUE(report.ok());
  ASSERT_EQ(report->corrupt_files.size(), 1u);
  auto after = store_->readManifest(kId);
  EXPECT_FALSE(after->files[0].corrupt);
  EXPECT_TRUE(after->files[1].corrupt);
  EXPECT_THAT(after->error, HasSubstr(m.files[1].path + " does not match its checksum"));
}

TEST_F(StorageTest, ReconcileRebuildsTheCatalogueFromTheDirectories) {
  interrupted();
  // A complete capture the catalogue never heard of (catalogue lost), and a row whose directory is gone.
  const std::string other = "20260102T120000Z-000001";
  ASSERT_TRUE(store_->createCapture(other).ok());
  Manifest done;
  done.capture_id = other;
  done.state = CaptureState::Complete;
  ASSERT_TRUE(store_->writeManifest(done).ok());
  CatalogueEntry ghost;
  ghost.id = "20250101T000000Z-999999";
  ghost.state = CaptureState::Complete;
  ASSERT_TRUE(catalogue_->upsert(ghost).ok());
  ASSERT_TRUE(catalogue_->setProcessing(kId, ProcessingState::Running, "", "").ok());
  fs::create_directories(store_->capturesDir() / ".deleting-20240101T000000Z-000000");
  auto report = reconcile(*store_, *catalogue_, "now");
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->rows_removed, std::vector<std::string>{ghost.id});
  EXPECT_EQ((*catalogue_->get(other))->state, CaptureState::Complete);
  EXPECT_EQ((*catalogue_->get(kId))->processing_state, ProcessingState::Interrupted);
  EXPECT_FALSE(fs::exists(store_->capturesDir() / ".deleting-20240101T000000Z-000000"));
}

// processed/ as an older daemon left it (no files.json): start-up records its files once; from then on they
// are listed with the recorded checksums, without hashing them again.
TEST_F(StorageTest, ReconcileRecordsTheFilesOfAnOlderProcessedDirectoryOnce) {
  Manifest done;
  done.capture_id = kId;
  done.state = CaptureState::Complete;
  ASSERT_TRUE(store_->createCapture(kId).ok());
  ASSERT_TRUE(store_->writeManifest(done).ok());
  const fs::path processed = store_->captureDir(kId) / "processed";
  fs::create_directories(processed / "oximetry");
  ASSERT_TRUE(writeFileAtomic(processed / "oximetry/sto2.tif", "map").ok());
  ASSERT_TRUE(writeFileAtomic(processed / "processing.log", "log").ok());
  const std::vector<FileEntry> before = store_->processedFiles(kId);  // hashed: nothing recorded yet
  ASSERT_EQ(before.size(), 2u);
  EXPECT_EQ(before[0].path, "processed/oximetry/sto2.tif");
  EXPECT_EQ(before[0].sha256, sha256Hex("map"));
  EXPECT_EQ(before[1].path, "processed/processing.log");

  auto report = reconcile(*store_, *catalogue_, "2026-01-01T12:00:00.000Z");
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->processed_indexed, 1);
  ASSERT_TRUE(fs::exists(processed / "files.json"));
  EXPECT_EQ(reconcile(*store_, *catalogue_, "2026-01-01T12:00:01.000Z")->processed_indexed, 0);

  ASSERT_TRUE(writeFileAtomic(processed / "processing.log", "changed later").ok());
  const std::vector<FileEntry> after = store_->processedFiles(kId);
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(after[0].sha256, before[0].sha256);
  EXPECT_EQ(after[1].sha256, sha256Hex("log"));  // the recorded one: not hashed again
  fs::remove(processed / "oximetry/sto2.tif");
  EXPECT_EQ(store_->processedFiles(kId).size(), 1u);  // a file removed since is not offered
}

TEST_F(StorageTest, DeleteRemovesTheCaptureAtOnce) {
  interrupted();
  ASSERT_TRUE(store_->deleteCapture(kId).ok());
  EXPECT_FALSE(fs::exists(store_->captureDir(kId)));
  EXPECT_EQ(store_->deleteCapture(kId).code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store_->deleteCapture("../../etc").code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace mvhsi::daemon
